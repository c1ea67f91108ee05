"""The sweep runner: runs on a local process pool (default) or on ``dask.distributed``.

:func:`run_sweep` takes a list of :class:`sim.sweep.spec.Run` (from a spec, or built by code such
as a benchmark's scenario table) and returns one row per run. Every worker executes
:func:`execute` (one walk, its perturbation applied to the plant before the first measurement);
a run that raises becomes a row with ``status = "error"`` and its message, never a crashed sweep.

**Nothing lost.** With ``out`` (a ``.jsonl`` file) each row is appended as it arrives, as ONE
``write`` of a complete line to a file opened with ``O_APPEND``, then ``fsync``: a kill leaves
the rows written so far and at worst a torn last line, which the next start drops (and reports).
Re-running skips the runs whose key (:attr:`~sim.spec.Run.key`, a hash of the parameters, the
push and the perturbation) is in the file already. When every run of the sweep is there, the file
is rewritten atomically (temporary file + ``os.replace``) with the sweep's rows in run order
(rows of other sweeps first, as they were), so a resumed sweep ends with the same file as an
uninterrupted one, timings aside.

**Rows** (JSON): ``key``, ``index``, ``spec`` {name, hash}, ``axes`` (grid values), ``sample``
(the random draw, or null), ``labels``, ``parameters`` (every walk parameter), ``push``,
``perturbation``, ``seed``, ``versions`` (Python and packages), ``status`` (``ok`` | ``error``),
``error``, ``outcome`` (survived, fell, fall cause and time, steps, the walk's metrics; push
fields) and ``timing`` (wall time, real-time factor, tick times, worker). Everything but
``timing`` is identical serially, on the local pool and on Dask.

Engines: ``dask=None`` a :class:`concurrent.futures.ProcessPoolExecutor` (spawn, ``workers``
processes, one BLAS thread each); ``dask="local"`` a ``distributed.LocalCluster`` of ``workers``
single-threaded worker processes on the loopback interface; ``dask="tcp://HOST:PORT"`` an
existing scheduler (its workers must be able to import this package). Dask is optional
(``pip install -e ".[dask]"``) and imported only for these two.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import sys
import time
import traceback
import warnings
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as futures_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from lipm_opt.io import atomic_write_text
from sim.sweep.errors import SweepError
from sim.sweep.spec import Run

__all__ = [
    "TIMING_KEYS",
    "ResultsFile",
    "SweepOutcome",
    "execute",
    "package_versions",
    "run_sweep",
    "walk_summary",
    "without_timing",
]

#: Walk-summary fields that are timings (moved to the row's ``timing``).
TIMING_KEYS = ("wall_time", "real_time_factor", "tick_us_median", "tick_us_p90")
_PACKAGES = ("zmp-walk", "numpy", "scipy", "mujoco", "pin", "casadi", "osqp", "qpsolvers")
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
_versions: dict[str, str] | None = None


def package_versions() -> dict[str, str]:
    """Python's and the simulation's package versions (``"missing"`` if not installed)."""
    global _versions
    if _versions is None:
        from importlib.metadata import PackageNotFoundError, version

        out = {"python": platform.python_version()}
        for name in _PACKAGES:
            try:
                out[name] = version(name)
            except PackageNotFoundError:
                out[name] = "missing"
        _versions = out
    return dict(_versions)


def without_timing(row: dict[str, Any]) -> dict[str, Any]:
    """The row without its ``timing`` (what must be identical whatever the engine)."""
    return {k: v for k, v in row.items() if k != "timing"}


def walk_summary(row: dict[str, Any]) -> dict[str, Any]:
    """The walk's :meth:`sim.walk.WalkReport.summary` rebuilt from an ``ok`` row (its outcome
    without the sweep's ``survived`` and push fields, its timings, its parameters): what
    ``sim bench`` writes per walk. ``step_records`` only if the sweep kept them."""
    if row.get("status") != "ok":
        raise SweepError(
            f"run {row.get('index')}: an error row has no walk summary ({row.get('error')})"
        )
    push = {"survived", "push_applied", "push_start", "push_end", "impulse"}
    out = {k: v for k, v in row["outcome"].items() if k not in push and k != "step_records"}
    out.update({k: row["timing"][k] for k in TIMING_KEYS}, parameters=row["parameters"])
    if "step_records" in row["outcome"]:
        out["step_records"] = row["outcome"]["step_records"]
    return out


def _single_thread() -> None:
    for var in _THREAD_VARS:
        os.environ.setdefault(var, "1")


def execute(run: Run, spec: dict[str, str] | None = None, step_records: bool = False) -> dict[str, Any]:
    """Run one walk (in a worker) and return its row; an exception becomes an error row.

    ``step_records`` keeps the walk's per-step records (``outcome["step_records"]``, as in
    :meth:`sim.walk.WalkReport.summary`); by default they are dropped to keep rows small."""
    from sim.push import PushSimulation
    from sim.sweep.perturb import apply_perturbation
    from sim.walk import WalkSimulation

    start = time.perf_counter()
    row: dict[str, Any] = {
        "key": run.key,
        "index": run.index,
        "spec": dict(spec or {}),
        "axes": run.axes,
        "sample": run.sample,
        "labels": run.labels,
        **run.payload(),
        "seed": run.params.seed,
        "versions": package_versions(),
        "status": "ok",
        "error": None,
        "outcome": None,
    }
    timing: dict[str, Any] = {"worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        if run.push is not None:
            ps = PushSimulation(run.params, run.push)
            apply_perturbation(ps.walk, run.perturbation)
            res = ps.run()
            report = res.report
            extra = {
                "survived": res.survived,
                "push_applied": res.applied,
                "push_start": res.push_start,
                "push_end": res.push_end,
                "impulse": res.impulse,
            }
        else:
            sim = WalkSimulation(run.params)
            apply_perturbation(sim, run.perturbation)
            report = sim.run()
            p = run.params
            survived = (
                not report.fell and report.steps_completed == p.steps and (report.stopped or not p.stop)
            )
            extra = {"survived": bool(survived)}
        summary = report.summary()
        summary.pop("parameters", None)
        if not step_records:
            summary.pop("step_records", None)
        for k in TIMING_KEYS:
            timing[k] = summary.pop(k, None)
        row["outcome"] = {**extra, **summary}
    except Exception as exc:
        row["status"] = "error"
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["traceback"] = traceback.format_exc(limit=-3)
    timing["run_time"] = time.perf_counter() - start
    row["timing"] = timing
    return row


# ------------------------------------------------------------------------------ results file
class ResultsFile:
    """A JSON Lines results file: tolerant reading, atomic appends, a final ordered rewrite."""

    def __init__(self, path: str | os.PathLike[str], flag: str = "--out") -> None:
        self.path = Path(path)
        #: The command-line flag that named the file (for error messages).
        self.flag = flag
        #: Torn last lines dropped when the file was read (a kill during a write).
        self.dropped = 0

    def read(self, repair: bool = False) -> list[dict[str, Any]]:
        """The rows; a torn (unterminated or unparsable) last line is dropped, and with
        ``repair`` the file is rewritten atomically without it. Raises SweepError for a bad line
        elsewhere."""
        if not self.path.exists():
            return []
        text = self.path.read_text(encoding="utf-8")
        lines = text.split("\n")
        tail = lines.pop()  # "" when the file ends with a newline
        rows: list[dict[str, Any]] = []
        for n, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                if n == len(lines) and not tail:
                    self.dropped += 1
                    continue
                raise SweepError(f"{self.flag} {self.path}: line {n} is not a JSON row") from None
        if tail.strip():
            self.dropped += 1
        if self.dropped and repair:
            atomic_write_text(self.path, "".join(json.dumps(r) + "\n" for r in rows))
        for r in rows:
            if not isinstance(r, dict) or "key" not in r:
                raise SweepError(
                    f"{self.flag} {self.path}: a row without a run key (not a sweep results file)"
                )
        return rows

    def append(self, row: dict[str, Any]) -> None:
        """Append one row: one ``write`` of a complete line (O_APPEND), then fsync."""
        data = (json.dumps(row, allow_nan=False) + "\n").encode()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            written = os.write(fd, data)
            if written != len(data):  # pragma: no cover (regular files write fully)
                raise OSError(f"short write to {self.path}")
            os.fsync(fd)
        finally:
            os.close(fd)

    def rewrite(self, rows: Sequence[dict[str, Any]]) -> None:
        """Replace the file with ``rows`` atomically."""
        atomic_write_text(self.path, "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows))


# ------------------------------------------------------------------------------------ engines
def process_pool(workers: int) -> ProcessPoolExecutor:
    """The worker pool of the code base (sweeps, ``sim bench``, ``sim push --grid``): ``workers``
    spawned processes, each with one BLAS/OpenMP thread (one core per walk)."""
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=_single_thread
    )


def _local_pool(
    pending: list[Run], spec: dict[str, str], workers: int, steps: bool
) -> Iterator[tuple[Run, Any]]:
    """(run, row or exception) as they finish, on :func:`process_pool`."""
    with process_pool(workers) as pool:
        futures = {pool.submit(execute, run, spec, steps): run for run in pending}
        try:
            for fut in futures_completed(futures):
                try:
                    yield futures[fut], fut.result()
                except Exception as exc:  # a worker died (BrokenProcessPool), pickling
                    yield futures[fut], exc
        finally:
            for fut in futures:
                fut.cancel()


def _import_dask() -> Any:
    try:
        import distributed
    except ImportError:
        raise SweepError(
            "--dask needs the optional dependency dask[distributed]: pip install -e '.[dask]'"
        ) from None
    return distributed


def connect_dask(address: str, workers: int) -> tuple[Any, Any]:
    """(client, cluster or None) for ``"local"`` (a LocalCluster of ``workers`` processes on
    127.0.0.1) or a scheduler ``address``; SweepError if it cannot be reached (10 s)."""
    import logging

    distributed = _import_dask()
    if address == "local":
        _single_thread()  # inherited by the worker processes
        with warnings.catch_warnings():  # the scheduler's HTTP port (no dashboard) may be taken
            warnings.filterwarnings("ignore", message="Port .* is already in use")
            cluster = distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        return distributed.Client(cluster), cluster
    try:
        return distributed.Client(address, timeout=10), None
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"--dask {address}: cannot reach the scheduler within 10 s ({exc})") from None


def _dask(
    pending: list[Run], spec: dict[str, str], client: Any, steps: bool
) -> Iterator[tuple[Run, Any]]:
    distributed = _import_dask()
    futures = {client.submit(execute, run, spec, steps, pure=False): run for run in pending}
    try:
        for fut in distributed.as_completed(list(futures)):
            try:
                yield futures[fut], fut.result()
            except Exception as exc:  # KilledWorker, a lost connection
                yield futures[fut], exc
    finally:
        client.cancel(list(futures))


# ------------------------------------------------------------------------------------- runner
@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did: the rows of every run (run order) and the counts."""

    rows: list[dict[str, Any]]
    ran: int = 0
    skipped: int = 0
    errors: int = 0
    lost: list[str] = field(default_factory=list)
    dropped_lines: int = 0
    wall_time: float = 0.0

    @property
    def walks_per_minute(self) -> float:
        return 60.0 * self.ran / self.wall_time if self.wall_time > 0 else float("nan")


def run_sweep(
    runs: Sequence[Run],
    workers: int = 2,
    dask: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool = True,
    spec: dict[str, str] | None = None,
    step_records: bool = False,
) -> SweepOutcome:
    """Run ``runs`` (see the module docstring); rows in run order, resumed from ``out``.

    ``spec`` ({"name", "hash"}) is copied into every row; ``step_records`` keeps the walks'
    per-step records in the rows (see :func:`execute`). Runs whose worker died or whose
    engine failed are not written (``lost``, their messages) and run again on the next call.
    Raises SweepError for duplicate run keys, a bad ``workers`` or an unreachable scheduler.
    """
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= 256:
        raise SweepError(f"workers must be an integer in [1, 256], got {workers!r}")
    keys = [r.key for r in runs]
    if len(set(keys)) != len(keys):
        first = next(k for k in keys if keys.count(k) > 1)
        idx = [i for i, k in enumerate(keys) if k == first]
        raise SweepError(f"runs {idx} are the same walk (key {first}); every run must differ")
    spec = dict(spec or {})
    results = ResultsFile(out) if out is not None else None
    done: dict[str, dict[str, Any]] = {}
    others: list[dict[str, Any]] = []
    wanted = set(keys)
    order: list[str] = []  # the file's row keys, in file order
    if results is not None:
        for row in results.read(repair=True):
            order.append(row["key"])
            if row["key"] in wanted and row["key"] not in done:
                done[row["key"]] = row
            elif row["key"] not in wanted:
                others.append(row)
    outcome = SweepOutcome(rows=[], skipped=len(done))
    outcome.dropped_lines = results.dropped if results is not None else 0
    pending = [r for r in runs if r.key not in done]
    # Longest walks first, so that the workers finish together.
    pending.sort(key=lambda r: -(r.params.steps + 2) * r.params.period)
    start = time.perf_counter()
    client = cluster = None
    if pending and dask is not None:
        client, cluster = connect_dask(dask, workers)  # before the bar: a bad address is one error
    try:
        if pending:
            engine = (
                _local_pool(pending, spec, workers, step_records)
                if client is None
                else _dask(pending, spec, client, step_records)
            )
            _run(engine, len(pending), spec, progress, results, done, order, outcome)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    outcome.wall_time = time.perf_counter() - start
    outcome.rows = [done[k] for k in keys if k in done]
    final = others + outcome.rows
    if results is not None and len(outcome.rows) == len(keys) and order != [r["key"] for r in final]:
        results.rewrite(final)
    return outcome


def _run(
    engine: Iterator[tuple[Run, Any]],
    total: int,
    spec: dict[str, str],
    progress: bool,
    results: ResultsFile | None,
    done: dict[str, dict[str, Any]],
    order: list[str],
    outcome: SweepOutcome,
) -> None:
    from tqdm import tqdm

    fell = 0
    with tqdm(
        total=total,
        unit="walk",
        disable=not progress,
        desc=spec.get("name", "sweep"),
        file=sys.stderr,
    ) as bar:
        for run, row in engine:
            bar.update(1)
            if isinstance(row, BaseException):
                outcome.lost.append(f"run {run.index}: {type(row).__name__}: {row}")
                continue
            done[row["key"]] = row
            outcome.ran += 1
            if row["status"] == "error":
                outcome.errors += 1
            elif row["outcome"]["fell"]:
                fell += 1
            if results is not None:
                results.append(row)
                order.append(row["key"])
            bar.set_postfix_str(f"fell {fell}, errors {outcome.errors}, lost {len(outcome.lost)}")
