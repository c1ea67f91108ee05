"""Read a sweep's results: a table grouped by the axes (markdown or CSV) and plots.

:func:`group_rows` groups the ``ok`` and ``error`` rows by the values of chosen axes (default:
every grid axis of the rows; random samples are averaged within their grid cell) and gives per
group: runs, survived, fell, errors, mean steps completed, mean CoM and ZMP RMS [mm], the
smallest raw ZMP margin [mm] and the most frequent fall cause. :func:`write_plots` draws

* survival maps: for two numeric axes (e.g. push force × phase, period × double-support ratio)
  the survived fraction per cell, annotated with the mean steps completed, one panel per value
  of the remaining grid axes (e.g. per push direction);
* CoM/ZMP RMS [mm] against each numeric axis or sampled key (every run a point, falls marked),
  and for a sampled key the survived fraction in up to 8 quantile bins of its draws.

All outputs are written atomically (temporary file + ``os.replace``).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lipm_opt.io import atomic_write, atomic_write_text
from sim.sweep.errors import SweepError

__all__ = [
    "axis_keys",
    "format_csv",
    "format_markdown",
    "group_rows",
    "results_frame",
    "write_plots",
]

COLUMNS = (
    "runs",
    "survived",
    "fell",
    "errors",
    "steps completed (mean)",
    "CoM RMS xy [mm]",
    "ZMP RMS xy [mm]",
    "ZMP margin min [mm]",
    "fall cause (most frequent)",
)


def axis_keys(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The grid axes of the rows, in their order of first appearance."""
    keys: list[str] = []
    for r in rows:
        for k in r.get("axes") or {}:
            if k not in keys:
                keys.append(k)
    return keys


def _flat(prefix: str, d: dict[str, Any] | None, out: dict[str, Any]) -> None:
    for k, v in (d or {}).items():
        if isinstance(v, dict):
            _flat(f"{prefix}{k}.", v, out)
        else:
            out[f"{prefix}{k}"] = tuple(v) if isinstance(v, list) else v


def results_frame(rows: str | Path | Sequence[dict[str, Any]]) -> Any:
    """A results file (``.jsonl`` path) or its rows as a ``pandas.DataFrame``, one row per run.

    Columns: ``key``, ``index``, ``status``, ``error``, ``seed``; each grid axis and sampled key
    under its own name (``period``, ``push.force``, ``perturb.mass_scale``); the walk's outcome
    fields (``survived``, ``fell``, ``fall_cause``, ``steps_completed``, ``com_rms_xy`` [m], ...);
    ``push.*``, ``perturbation.*`` and ``timing.*``; lists become tuples. Needs pandas
    (``pip install -e ".[notebooks]"``); raises SweepError without it.
    """
    try:
        import pandas as pd
    except ImportError:
        raise SweepError('results_frame needs pandas: pip install -e ".[notebooks]"') from None
    if isinstance(rows, str | Path):
        from sim.sweep.runner import ResultsFile

        rows = ResultsFile(rows, "rows").read()
    records = []
    for r in rows:
        out: dict[str, Any] = {k: r.get(k) for k in ("key", "index", "status", "error", "seed")}
        out.update({k: value_of(r, k) for k in [*(r.get("axes") or {}), *(r.get("sample") or {})]})
        _flat("", r.get("outcome"), out)
        _flat("push.", r.get("push"), out)
        _flat("perturbation.", r.get("perturbation"), out)
        _flat("timing.", r.get("timing"), out)
        records.append(out)
    return pd.DataFrame.from_records(records)


def sample_keys(rows: Sequence[dict[str, Any]]) -> list[str]:
    keys: list[str] = []
    for r in rows:
        for k in r.get("sample") or {}:
            if k != "index" and k not in keys:
                keys.append(k)
    return keys


def value_of(row: dict[str, Any], key: str) -> Any:
    """The row's value of an axis or sampled key (None if it has none)."""
    for part in ("axes", "sample"):
        d = row.get(part) or {}
        if key in d:
            return d[key]
    return None


def _mean(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return sum(xs) / len(xs) if xs else None


def _group_key(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def group_rows(
    rows: Sequence[dict[str, Any]], by: Sequence[str] | None = None
) -> tuple[list[str], list[list[Any]]]:
    """(header, table rows): one table row per combination of the ``by`` keys (default: every
    grid axis), in order of first appearance (the spec's order; sorted by value when a sampled
    key is among them). Raises SweepError for an unknown ``by`` key."""
    keys = list(by) if by is not None else axis_keys(rows)
    known = set(axis_keys(rows)) | set(sample_keys(rows))
    for k in keys:
        if k not in known:
            raise SweepError(
                f"--by {k}: not an axis of the results; axes: {', '.join(sorted(known)) or 'none'}"
            )
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(_group_key(value_of(r, k)) for k in keys), []).append(r)
    items = list(groups.items())
    if set(keys) & set(sample_keys(rows)):  # grouped by a sampled key: by value (grid: spec order)
        try:
            items.sort(key=lambda kv: kv[0])
        except TypeError:
            pass
    table = []
    for g, members in items:
        ok = [r for r in members if r["status"] == "ok"]
        outs = [r["outcome"] for r in ok]
        causes = Counter(o["fall_cause"] for o in outs if o["fell"])
        margin = [o.get("zmp_margin_min") for o in outs if o.get("zmp_margin_min") is not None]
        table.append(
            [
                *g,
                len(members),
                sum(o["survived"] for o in outs),
                sum(o["fell"] for o in outs),
                len(members) - len(ok),
                _mean([o["steps_completed"] for o in outs]),
                _scaled(_mean([o.get("com_rms_xy") for o in outs])),
                _scaled(_mean([o.get("zmp_rms_xy") for o in outs])),
                _scaled(min(margin) if margin else None),
                causes.most_common(1)[0][0] if causes else "",
            ]
        )
    return [*keys, *COLUMNS], table


def _scaled(x: float | None) -> float | None:
    return None if x is None else 1e3 * x


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
    if isinstance(v, tuple | list):
        return "(" + ", ".join(_cell(x) for x in v) + ")"
    return str(v)


def format_markdown(header: list[str], table: list[list[Any]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in table]
    return "\n".join(lines)


def format_csv(header: list[str], table: list[list[Any]]) -> str:
    """CSV text (full precision, empty cells for missing values)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in table:
        w.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


def _numeric(rows: Sequence[dict[str, Any]], key: str) -> bool:
    vals = {value_of(r, key) for r in rows if not isinstance(value_of(r, key), list)}
    return len(vals) >= 2 and all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


def _save(fig: Any, path: Path) -> Path:
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight"))
    return path


def write_plots(rows: Sequence[dict[str, Any]], directory: str | Path) -> list[Path]:
    """Survival maps and RMS-against-perturbation plots of ``rows`` into ``directory`` (created);
    returns the files written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        return files
    grid = axis_keys(ok)
    numeric = [k for k in grid if _numeric(ok, k)]
    # Survival maps: the first two numeric grid axes; panels over the other grid axes.
    if len(numeric) >= 2:
        kx, ky = numeric[0], numeric[1]
        rest = [k for k in grid if k not in (kx, ky)]
        panels: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        for r in ok:
            panels.setdefault(tuple(_group_key(value_of(r, k)) for k in rest), []).append(r)
        if len(panels) <= 16:
            xs = sorted({value_of(r, kx) for r in ok})
            ys = sorted({value_of(r, ky) for r in ok})
            n = len(panels)
            cols = min(n, 4)
            nrows = math.ceil(n / cols)
            fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.6 * nrows), squeeze=False)
            for ax, (pk, members) in zip(axes.flat, panels.items(), strict=False):
                surv = np.full((len(ys), len(xs)), np.nan)
                steps = np.full((len(ys), len(xs)), np.nan)
                cells: dict[tuple[int, int], list[dict[str, Any]]] = {}
                for r in members:
                    cells.setdefault((ys.index(value_of(r, ky)), xs.index(value_of(r, kx))), []).append(
                        r
                    )
                for (i, j), rs in cells.items():
                    surv[i, j] = np.mean([r["outcome"]["survived"] for r in rs])
                    steps[i, j] = np.mean([r["outcome"]["steps_completed"] for r in rs])
                im = ax.imshow(surv, origin="lower", cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
                for (i, j), _ in cells.items():
                    ax.text(j, i, f"{steps[i, j]:.3g}", ha="center", va="center", fontsize=7)
                ax.set_xticks(range(len(xs)), [_cell(v) for v in xs], fontsize=7, rotation=45)
                ax.set_yticks(range(len(ys)), [_cell(v) for v in ys], fontsize=7)
                ax.set_xlabel(kx)
                ax.set_ylabel(ky)
                ax.set_title(
                    ", ".join(f"{k} = {_cell(v)}" for k, v in zip(rest, pk, strict=True)) or "all",
                    fontsize=8,
                )
            for ax in list(axes.flat)[n:]:
                ax.set_visible(False)
            fig.colorbar(im, ax=axes, shrink=0.8, label="survived fraction (text: mean steps completed)")
            files.append(_save(fig, out / f"survival_{_slug(kx)}_{_slug(ky)}.png"))
            plt.close(fig)
    elif len(numeric) == 1:
        k = numeric[0]
        xs = sorted({value_of(r, k) for r in ok})
        fig, ax = plt.subplots(figsize=(5.5, 3.5))
        ax.plot(
            xs,
            [np.mean([r["outcome"]["survived"] for r in ok if value_of(r, k) == x]) for x in xs],
            "o-",
        )
        ax.set_xlabel(k)
        ax.set_ylabel("survived fraction")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        files.append(_save(fig, out / f"survival_{_slug(k)}.png"))
        plt.close(fig)
    # RMS against every numeric axis / sampled key.
    sampled = [s for s in sample_keys(ok) if _numeric(ok, s)]
    for k in [*numeric, *sampled]:
        fig, axes = plt.subplots(
            1, 3 if k in sampled else 2, figsize=(14.0 if k in sampled else 9.5, 3.5)
        )
        x = np.array([value_of(r, k) for r in ok], dtype=float)
        fell = np.array([r["outcome"]["fell"] for r in ok])
        for ax, metric, label in zip(
            axes[:2], ("com_rms_xy", "zmp_rms_xy"), ("CoM RMS xy [mm]", "ZMP RMS xy [mm]"), strict=True
        ):
            y = np.array(
                [np.nan if r["outcome"].get(metric) is None else 1e3 * r["outcome"][metric] for r in ok]
            )
            ax.plot(x[~fell], y[~fell], "o", ms=4, label="walked", color="tab:blue")
            if fell.any():
                ax.plot(x[fell], y[fell], "x", ms=5, label="fell", color="tab:red")
            ax.set_xlabel(k)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        if k in sampled:  # random draws: the survived fraction in (up to) 8 quantile bins
            edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, 9)))
            idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, max(len(edges) - 2, 0))
            surv = np.array([r["outcome"]["survived"] for r in ok], dtype=float)
            mids = [x[idx == i].mean() for i in range(len(edges) - 1) if (idx == i).any()]
            frac = [surv[idx == i].mean() for i in range(len(edges) - 1) if (idx == i).any()]
            axes[2].plot(mids, frac, "o-")
            axes[2].set_ylim(-0.05, 1.05)
            axes[2].set_xlabel(f"{k} (bin means)")
            axes[2].set_ylabel("survived fraction")
            axes[2].grid(alpha=0.3)
        fig.tight_layout()
        files.append(_save(fig, out / f"rms_vs_{_slug(k)}.png"))
        plt.close(fig)
    return files


def write_table(path: str | Path, header: list[str], table: list[list[Any]]) -> Path:
    """The table as CSV (``.csv``) or markdown (other suffixes), atomically."""
    p = Path(path)
    text = (
        format_csv(header, table)
        if p.suffix.lower() == ".csv"
        else format_markdown(header, table) + "\n"
    )
    return atomic_write_text(p, text)
