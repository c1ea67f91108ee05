"""The whole-body QP and its solvers.

Problem, over the 12 joint velocities x = qdot [rad/s]::

    minimize    1/2 x^T H x + c^T x
    subject to  G x <= h          (optional: the ZMP constraint)
                A x  = b          (double support: the second foot held)
                lower <= x <= upper   (joint limits, feasible by construction)

``solver`` names a solver of `qpsolvers <https://qpsolvers.github.io/qpsolvers/>`_ ("osqp",
"daqp", "proxqp", "quadprog", ... whatever is installed). Through qpsolvers every call builds the
solver from scratch; for OSQP that setup dominates (about 0.6 ms per tick here), so by default
(``native=True``) "osqp" keeps one OSQP workspace per problem shape, updates its matrices and
vectors each tick and warm-starts from the last primal-dual solution, and "daqp" is called
directly (warm-started from the last multipliers), skipping the wrapper's conversions. Settings
are explicit (:class:`OsqpSettings`): OSQP's default ``eps = 1e-3`` lets solutions cross joint
limits (pink#163).

Every result is checked: the solver's own status *and* the primal residual (constraint violation)
and dual residual (stationarity) recomputed here; a failure raises
:class:`~wbc_qp.exceptions.QpSolveError` carrying the problem, so the caller picks a fallback.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
import osqp
import qpsolvers
import scipy.sparse as sp

from .exceptions import QpSolveError, WbcInputError, check_positive

_OSQP_NEW_NAMES = int(osqp.__version__.split(".")[0]) >= 1
_OSQP_INF = 1e30
_REJECTED = object()  # _OsqpWorkspace.solve_box: OSQP refused the data


@dataclass(frozen=True)
class OsqpSettings:
    """OSQP settings, always passed explicitly.

    Attributes:
        eps_abs, eps_rel: termination tolerances, in (0, 1e-6] (pink#163: 1e-3 crosses limits).
        polish: polish the solution on the detected active set (exact when it succeeds).
        warm_start: start from the last solution.
        max_iter: ADMM iteration cap.
        polish_refine_iter: iterative refinement steps of polishing.
    """

    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    polish: bool = True
    warm_start: bool = True
    max_iter: int = 4000
    polish_refine_iter: int = 3

    def __post_init__(self) -> None:
        for name in ("eps_abs", "eps_rel"):
            v = getattr(self, name)
            if not (0.0 < v <= 1e-6):
                raise WbcInputError(f"OsqpSettings.{name} must be in (0, 1e-6], got {v}")
        if self.max_iter < 1:
            raise WbcInputError(f"OsqpSettings.max_iter must be >= 1, got {self.max_iter}")

    def as_osqp_kwargs(self) -> dict[str, Any]:
        """The settings under the names of the installed OSQP version."""
        d = asdict(self)
        polish, warm = d.pop("polish"), d.pop("warm_start")
        if _OSQP_NEW_NAMES:
            d.update(polishing=polish, warm_starting=warm)
        else:
            d.update(polish=polish, warm_start=warm)
        d["verbose"] = False
        return d


class QpProblem(NamedTuple):
    """A QP over joint velocities (module docstring); ``None`` for absent constraint blocks."""

    H: np.ndarray
    c: np.ndarray
    G: np.ndarray | None
    h: np.ndarray | None
    A: np.ndarray | None
    b: np.ndarray | None
    lower: np.ndarray | None
    upper: np.ndarray | None

    def to_qpsolvers(self) -> qpsolvers.Problem:
        """The same problem as a :class:`qpsolvers.Problem`."""
        return qpsolvers.Problem(self.H, self.c, self.G, self.h, self.A, self.b, self.lower, self.upper)

    def copy(self) -> QpProblem:
        """Deep copy (kept by exceptions)."""
        return QpProblem(*(None if a is None else np.array(a, copy=True) for a in self))


class QpResult(NamedTuple):
    """A checked QP solution.

    Attributes:
        x: primal solution [rad/s].
        solver: solver that produced it.
        status: solver status string.
        iterations: solver iterations (-1 if not reported).
        primal_residual: max constraint violation (inf-norm).
        dual_residual: stationarity residual ``|H x + c + G^T z + A^T y + z_box|_inf``.
        z, y, z_box: multipliers of G, A and the box (None when absent).
    """

    x: np.ndarray
    solver: str
    status: str
    iterations: int
    primal_residual: float
    dual_residual: float
    z: np.ndarray | None
    y: np.ndarray | None
    z_box: np.ndarray | None


def primal_residual(p: QpProblem, x: np.ndarray) -> float:
    """Max violation of the constraints of ``p`` at ``x`` (0 when feasible, NaN for a non-finite x)."""
    if not np.isfinite(x).all():
        return float("nan")
    r = 0.0
    if p.lower is not None and p.upper is not None:
        r = max(r, float(np.maximum(p.lower - x, x - p.upper).max()))
    elif p.lower is not None:
        r = max(r, float((p.lower - x).max()))
    elif p.upper is not None:
        r = max(r, float((x - p.upper).max()))
    if p.G is not None and p.G.shape[0]:
        r = max(r, float((p.G @ x - p.h).max()))
    if p.A is not None and p.A.shape[0]:
        r = max(r, float(np.abs(p.A @ x - p.b).max()))
    return r


_MAX = np.maximum.reduce  # (the ufunc's own reduce: ndarray.max adds a Python-level wrapper)


def _box_violation(lower: np.ndarray | None, upper: np.ndarray | None, x: np.ndarray) -> float:
    """Max violation of ``lower <= x <= upper`` (NaN for a non-finite x)."""
    if lower is not None and upper is not None:  # (both: the controller's case)
        r = float(_MAX(np.maximum(lower - x, x - upper)))
        if not math.isfinite(r):  # NaN or inf in x (or a NaN bound) makes r NaN or inf
            return float("nan")
        return max(r, 0.0)
    else:
        r = 0.0
        if lower is not None:
            r = float((lower - x).max())
        if upper is not None:
            r = max(r, float((x - upper).max())) if r == r else r
    if not math.isfinite(r) or not math.isfinite(float(x @ x)):
        return float("nan")
    return max(r, 0.0)


def dual_residual(
    p: QpProblem, x: np.ndarray, z: np.ndarray | None, y: np.ndarray | None, z_box: np.ndarray | None
) -> float:
    """Stationarity residual of the Lagrangian at (x, z, y, z_box)."""
    g = p.H @ x
    g += p.c
    if p.G is not None and z is not None and p.G.shape[0]:
        g += p.G.T @ z
    if p.A is not None and y is not None and p.A.shape[0]:
        g += p.A.T @ y
    if z_box is not None:
        g += z_box
    return float(_MAX(np.abs(g, out=g)))


def available_solvers() -> list[str]:
    """QP solvers usable by name (those qpsolvers finds installed)."""
    return list(qpsolvers.available_solvers)


class _OsqpWorkspace:
    """One persistent OSQP solver for a fixed problem shape (n, m_G, m_A).

    OSQP's matrices: P (upper triangle, dense n x n block) and A = [I; G; A_eq]. One extra
    *anchor* variable s (cost 1/2 s² - s, constraint s <= 0, hence s = 0 with multiplier 1) keeps
    one constraint active at every optimum, so that polishing always runs on the active set and
    OSQP 1.x does not print "Polishing not needed" at each solve (osqp/osqp#785). It does not
    couple to the joint velocities and is stripped from the results.
    """

    def __init__(self, n: int, m_g: int, m_a: int, settings: OsqpSettings) -> None:
        self.n, self.m_g, self.m_a = n, m_g, m_a
        self.m = n + m_g + m_a  # rows seen by the caller
        n_o, m_o = n + 1, n + m_g + m_a + 1
        iu = np.triu_indices(n)
        order = np.lexsort((iu[0], iu[1]))
        self._p_rows, self._p_cols = iu[0][order], iu[1][order]
        self._p_flat = (self._p_rows * n + self._p_cols).astype(np.intp)  # into H.ravel()
        p_indices = np.concatenate([self._p_rows, [n]]).astype(np.int64)
        p_indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1)), [n * (n + 1) // 2 + 1]]).astype(
            np.int64
        )
        self._p_pattern = (p_indices, p_indptr)
        self._px = np.ones(p_indices.shape[0])
        rpc = 1 + m_g + m_a
        a_indices = np.empty(n * rpc + 1, dtype=np.int64)
        for j in range(n):
            a_indices[j * rpc] = j
            a_indices[j * rpc + 1 : (j + 1) * rpc] = np.arange(n, self.m)
        a_indices[-1] = m_o - 1
        self._a_pattern = (
            a_indices,
            np.concatenate([np.arange(0, n * rpc + 1, rpc), [n * rpc + 1]]).astype(np.int64),
        )
        self._ax = np.ones(n * rpc + 1)
        self._q = np.empty(n_o)
        self._q[n] = -1.0
        self._l = np.empty(m_o)
        self._u = np.empty(m_o)
        self._l[-1], self._u[-1] = -_OSQP_INF, 0.0
        self._shape = (n_o, m_o)
        self.settings = settings
        self.solver: osqp.OSQP | None = None
        self._ext: Any = None
        self._views()

    def _views(self) -> None:
        """Views of the data vectors written by :meth:`_fill` (made once, not per tick)."""
        n = self.n
        self._px_head = self._px[:-1]
        self._ax_mat = self._ax[:-1].reshape(n, 1 + self.m_g + self.m_a)
        self._q_head, self._l_head, self._u_head = self._q[:n], self._l[:n], self._u[:n]

    def _fill(self, p: QpProblem) -> None:
        n, m_g, m_a = self.n, self.m_g, self.m_a
        np.take(p.H, self._p_flat, out=self._px_head)
        if m_g or m_a:
            ax = self._ax_mat
            if m_g:
                ax[:, 1 : 1 + m_g] = p.G.T
            if m_a:
                ax[:, 1 + m_g :] = p.A.T
        self._q_head[:] = p.c
        lo, up = self._l, self._u
        if p.lower is None:
            lo[:n] = -_OSQP_INF
        else:
            np.maximum(p.lower, -_OSQP_INF, out=self._l_head)
        if p.upper is None:
            up[:n] = _OSQP_INF
        else:
            np.minimum(p.upper, _OSQP_INF, out=self._u_head)
        if m_g:
            lo[n : n + m_g] = -_OSQP_INF
            up[n : n + m_g] = np.minimum(p.h, _OSQP_INF)
        if m_a:
            lo[n + m_g : n + m_g + m_a] = p.b
            up[n + m_g : n + m_g + m_a] = p.b

    def solve_box(self, h: np.ndarray, c: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Any:
        """:meth:`solve` of a problem with the box alone (no G, no A), the per-tick case, once
        the solver is set up under OSQP 1.x: the same data written and the same calls to the
        extension, without the general path's branches. Returns the extension (its ``info`` and
        ``solution``), or None when :meth:`solve` must run (first call, older OSQP)."""
        ext = self._ext
        if ext is None or self.m_g or self.m_a:
            return None
        h.take(self._p_flat, out=self._px_head)  # (as np.take, without its Python wrappers)
        self._q_head[:] = c
        np.maximum(lower, -_OSQP_INF, out=self._l_head)
        np.minimum(upper, _OSQP_INF, out=self._u_head)
        # (a nonzero exit flag: OSQP rejected the data and kept the previous problem)
        if ext.update_data_vec(q=self._q, l=self._l, u=self._u) or ext.update_data_mat(
            P_x=self._px, P_i=None, A_x=None, A_i=None
        ):
            return _REJECTED
        ext.solve()
        return ext

    def _rejected(self, status: str) -> tuple[np.ndarray, np.ndarray, str, int, int]:
        """The result of data OSQP refused (status_val 0: not solved, the caller fails)."""
        return np.full(self.n, np.nan), np.full(self.m, np.nan), status, 0, 0

    def solve(self, p: QpProblem) -> tuple[np.ndarray, np.ndarray, str, int, int]:
        """Returns (x, y, status, status_val, iterations) without the anchor."""
        self._fill(p)
        n_o, m_o = self._shape
        if self.solver is None:
            pm = sp.csc_matrix((self._px.copy(), *self._p_pattern), shape=(n_o, n_o))
            am = sp.csc_matrix((self._ax.copy(), *self._a_pattern), shape=(m_o, n_o))
            solver = osqp.OSQP()
            try:
                solver.setup(
                    P=pm,
                    q=self._q.copy(),
                    A=am,
                    l=self._l.copy(),
                    u=self._u.copy(),
                    **self.settings.as_osqp_kwargs(),
                )
            except (ValueError, osqp.OSQPException) as exc:  # data rejected (e.g. lower > upper)
                return self._rejected(f"OSQP setup rejected the problem data ({exc!r})")
            self.solver = solver
            self._ext = getattr(self.solver, "_solver", None) if _OSQP_NEW_NAMES else None
        elif self._ext is not None:
            # OSQP 1.x: the extension's own update/solve, as ``OSQP.update``/``OSQP.solve`` call
            # them (same order, vectors already clipped to +-OSQP_INFTY by ``_fill``) without the
            # wrapper's per-call bookkeeping (derivative cache, info namespace): ~35 µs a tick.
            # A = [I; anchor] alone is constant: only P changes then. A nonzero exit flag: OSQP
            # rejected the data and kept the previous problem.
            a_x = self._ax if (self.m_g or self.m_a) else None
            if self._ext.update_data_vec(q=self._q, l=self._l, u=self._u) or (
                self._ext.update_data_mat(P_x=self._px, P_i=None, A_x=a_x, A_i=None)
            ):
                return self._rejected("OSQP rejected the problem data (update exit flag)")
        else:
            self.solver.update(Px=self._px, Ax=self._ax, q=self._q, l=self._l, u=self._u)
        ext = self._ext
        if ext is not None:
            ext.solve()
            info, sol = ext.info, ext.solution
            x, y = sol.x, sol.y
        else:
            res = self.solver.solve(raise_error=False) if _OSQP_NEW_NAMES else self.solver.solve()
            info, x, y = res.info, res.x, res.y
        return x[: self.n], y[: self.m], str(info.status), int(info.status_val), int(info.iter)


class QpSolver:
    """Solve :class:`QpProblem` s with a solver chosen by name, checking every solution.

    Args:
        solver: qpsolvers name; "osqp" by default.
        osqp_settings: explicit OSQP settings (also used for "osqp" through qpsolvers).
        native: use the solver's own API where that is much cheaper than qpsolvers: "osqp" keeps
            and updates one workspace per problem shape (warm-started), "daqp" is called directly.
            Other solvers, and every solver with ``native=False``, go through qpsolvers.
        primal_tol: accepted constraint violation of the raw solution [units of the constraint];
            for the bounds relative to 1 + |x|_inf [rad/s], before the projection onto them.
        dual_tol: accepted stationarity residual, relative to ``1 + |c|_inf``.
    """

    NATIVE = ("osqp", "daqp")

    def __init__(
        self,
        solver: str = "osqp",
        osqp_settings: OsqpSettings | None = None,
        native: bool = True,
        primal_tol: float = 1e-5,
        dual_tol: float = 1e-5,
    ) -> None:
        if solver not in available_solvers():
            raise WbcInputError(
                f"solver must be one of the installed QP solvers {available_solvers()}, got {solver!r}"
            )
        self.solver = solver
        self.osqp_settings = osqp_settings or OsqpSettings()
        self.native = bool(native) and solver in self.NATIVE
        self.primal_tol = check_positive("primal_tol", primal_tol)
        self.dual_tol = check_positive("dual_tol", dual_tol)
        self._workspaces: dict[tuple[int, int, int], _OsqpWorkspace] = {}
        self._last_x: np.ndarray | None = None
        self._last_dual: np.ndarray | None = None
        self._daqp_buffers: dict[tuple[int, int, int], tuple] = {}
        self._daqp: Any = None  # the daqp module, imported on first use
        self._name = self.solver if self.native else f"{self.solver}/qpsolvers"
        #: box-only problems take the inlined path (_check_box): native OSQP once its workspace
        #: exists, native DAQP always
        self._box_path = solver if self.native else ""
        if self.native:
            self._backend = self._solve_osqp_native if solver == "osqp" else self._solve_daqp_native
        else:
            self._backend = self._solve_qpsolvers
        self.n_solves = 0
        self.n_failures = 0

    @property
    def name(self) -> str:
        """Solver label: ``"osqp"``, ``"daqp"`` (native) or ``"<name>/qpsolvers"``."""
        return self._name

    def reset(self) -> None:
        """Forget warm-start data and workspaces."""
        self._workspaces.clear()
        self._last_x = None
        self._last_dual = None

    def _solver_kwargs(self) -> dict[str, Any]:
        if self.solver == "osqp":
            return self.osqp_settings.as_osqp_kwargs()
        if self.solver == "proxqp":
            return {"eps_abs": 1e-9, "eps_rel": 0.0}
        return {}

    # ------------------------------------------------------------------ backends
    def _solve_osqp_native(self, p: QpProblem, n: int, m_g: int, m_a: int) -> tuple:
        key = (n, m_g, m_a)
        ws = self._workspaces.get(key)
        if ws is None:
            ws = self._workspaces[key] = _OsqpWorkspace(n, m_g, m_a, self.osqp_settings)
        x, y_all, status, status_val, iters = ws.solve(p)
        # 1 "solved", 2 "solved inaccurate" (ill-conditioned H, e.g. straight knees): both go on to
        # the residual checks of :meth:`solve`, which decide
        found = status_val in (1, 2)
        z_box = y_all[:n]
        z = y_all[n : n + m_g] if m_g else None
        y = y_all[n + m_g :] if m_a else None
        return x, found, status, iters, z, y, z_box

    def _solve_daqp_native(self, p: QpProblem, n: int, m_g: int, m_a: int) -> tuple:
        daqp = self._daqp
        if daqp is None:
            import daqp

            self._daqp = daqp
        m = m_g + m_a
        key = (n, m_g, m_a)
        buf = self._daqp_buffers.get(key)
        if buf is None:
            sense = np.zeros(n + m, dtype=np.intc)
            sense[n + m_g :] = 5  # equality rows
            lower = np.empty(n + m)
            lower[n : n + m_g] = -_OSQP_INF
            buf = self._daqp_buffers[key] = (np.empty((m, n)), np.empty(n + m), lower, sense)
        a_tot, upper, lower, sense = buf
        if m == 0 and p.upper is not None and p.lower is not None:  # the box alone: as given
            upper, lower = p.upper, p.lower
        else:
            upper[:n] = _OSQP_INF if p.upper is None else p.upper
            lower[:n] = -_OSQP_INF if p.lower is None else p.lower
        if m_g:
            a_tot[:m_g] = p.G
            np.minimum(p.h, _OSQP_INF, out=upper[n : n + m_g])
        if m_a:
            a_tot[m_g:] = p.A
            upper[n + m_g :] = p.b
            lower[n + m_g :] = p.b
        dual = (
            self._last_dual
            if self._last_dual is not None and self._last_dual.shape == (n + m,)
            else None
        )
        x, _, exitflag, info = daqp.solve(p.H, p.c, a_tot, upper, lower, sense, dual_start=dual)
        found = exitflag > 0
        lam = info["lam"]
        # warm start only from an active set: a dual start of zeros costs ~1 µs and saves nothing
        self._last_dual = lam if found and lam.any() else None
        z = lam[n : n + m_g] if m_g else None
        y = lam[n + m_g :] if m_a else None
        status = "solved" if exitflag == 1 else f"exitflag {exitflag}"
        return x, found, status, info["iterations"], z, y, lam[:n]

    def _solve_qpsolvers(self, p: QpProblem, n: int, m_g: int, m_a: int) -> tuple:
        init = self._last_x if self._last_x is not None and self._last_x.shape == (n,) else None
        sent = p
        keep = None
        if m_g and not np.isfinite(p.h).all():
            keep = np.isfinite(p.h)  # inactive padding rows (h = +inf)
            sent = p._replace(G=p.G[keep], h=p.h[keep])
        anchor = self.solver == "osqp"
        if anchor:  # see _OsqpWorkspace: keeps polishing from printing (osqp/osqp#785)
            sent = _with_anchor(sent)
            init = None if init is None else np.append(init, 0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(
                sent.to_qpsolvers(), solver=self.solver, initvals=init, **self._solver_kwargs()
            )
        x, z, y, z_box = sol.x, sol.z, sol.y, sol.z_box
        found = bool(sol.found) and x is not None and bool(np.isfinite(x).all())
        if found and anchor:
            x, z, z_box = x[:n], (z[:-1] if z is not None and z.shape[0] > 1 else None), z_box[:n]
            if z is None and m_g:
                z = np.zeros(int(keep.sum()) if keep is not None else m_g)
        if found and keep is not None and z is not None:
            z_full = np.zeros(m_g)
            z_full[keep] = z
            z = z_full
        iters = -1
        info = sol.extras.get("info") if isinstance(sol.extras, dict) else None
        if info is not None and hasattr(info, "iter"):
            iters = int(info.iter)
        return x, found, "found" if found else "not found", iters, z, y, z_box

    def solve(self, problem: QpProblem, slack_rows: Sequence[tuple[int, np.ndarray]] = ()) -> QpResult:
        """Solve, project onto the box, re-check; raise :class:`QpSolveError` on any failure.

        Acceptance: the solver's status, then the residuals of the raw solution: bounds violated
        by at most ``primal_tol (1 + |x|_inf)`` (relative, as the solvers' own stopping rules),
        rows of G and A by at most ``primal_tol``, stationarity <= ``dual_tol (1 + |c|_inf)``.
        The raw solution of an iterative solver (OSQP without a successful polish, proxqp) may
        cross a bound by a few 1e-6: it is projected onto the box ``lower <= x <= upper``, so the
        returned ``x`` meets every bound exactly (tolerance 0), and the rows of G and A are
        re-checked at the projected point. ``slack_rows`` lists the slack variables of soft
        constraints as (variable index, its rows of G, each with coefficient -1 on it): a slack
        only measures its rows' violation, so before the row check and again after the projection
        each slack is raised just enough to cover its rows (an unpolished OSQP point left a 3 m
        ZMP slack 36 µm short under a 300 N push; the stationarity check still judges the raw
        solution).
        """
        self.n_solves += 1
        lo, up = problem.lower, problem.upper
        if (
            self._box_path
            and problem.G is None
            and problem.A is None
            and lo is not None
            and up is not None
        ):
            n = problem.c.shape[0]
            if self._box_path == "daqp":
                return self._solve_daqp_box(problem, n)
            ws = self._workspaces.get((n, 0, 0))
            ext = None if ws is None else ws.solve_box(problem.H, problem.c, lo, up)
            if ext is _REJECTED:
                self._fail(problem, "OSQP rejected the problem data (update exit flag)", {})
            if ext is not None:
                info, sol = ext.info, ext.solution
                status, iters = str(info.status), int(info.iter)
                if info.status_val not in (1, 2):  # as _solve_osqp_native: (inaccurate) go on
                    self._fail(problem, status, {"iterations": iters})
                return self._check_box(problem, sol.x[:n], sol.y[:n], status, iters)
        n = problem.c.shape[0]
        m_g = 0 if problem.G is None else problem.G.shape[0]
        m_a = 0 if problem.A is None else problem.A.shape[0]
        x, found, status, iters, z, y, z_box = self._backend(problem, n, m_g, m_a)
        if not found or x is None:
            self._fail(problem, status, {"iterations": iters})
        lo, up, g_mat = problem.lower, problem.upper, problem.G
        box = _box_violation(lo, up, x)  # NaN for a non-finite x
        dr = dual_residual(problem, x, z, y, z_box)
        rows = problem.A is not None or (g_mat is not None and g_mat.shape[0] > 0)
        x = np.array(x, dtype=float, copy=True)
        if slack_rows and g_mat is not None:
            _cover_slacks(x, problem, slack_rows)
        pr_rows = primal_residual(problem._replace(lower=None, upper=None), x) if rows else 0.0
        pr = max(box, pr_rows)
        # Both scales are >= 1: they are needed (plain floats, cheaper than numpy reductions on a
        # dozen entries) only when a residual exceeds its unscaled tolerance.
        p_tol, d_tol = self.primal_tol, self.dual_tol
        dual_scale = 1.0 if dr <= d_tol else 1.0 + max(map(abs, problem.c.tolist()))
        box_scale = 1.0 if box <= p_tol or box != box else 1.0 + max(map(abs, x.tolist()))
        # bounds: relative, like the solvers' own stopping rules (the point is projected below)
        if not (
            box <= p_tol * box_scale and pr_rows <= p_tol and dr <= d_tol * dual_scale
        ):  # also catches NaN
            self._fail(
                problem,
                f"{status}, residual check failed",
                {
                    "iterations": iters,
                    "primal_residual": pr,
                    "dual_residual": dr,
                    "dual_scale": 1.0 + max(map(abs, problem.c.tolist())),
                },
            )
        if box > 0.0:  # project onto the box, re-cover the soft rows, re-check the rest
            if lo is not None:
                np.maximum(x, lo, out=x)
            if up is not None:
                np.minimum(x, up, out=x)
            if slack_rows and g_mat is not None:
                _cover_slacks(x, problem, slack_rows)
            if rows:
                pr = primal_residual(problem, x)
                if not pr <= self.primal_tol:
                    self._fail(
                        problem,
                        f"{status}, residual check failed after the projection onto the bounds",
                        {"iterations": iters, "primal_residual": pr},
                    )
            else:
                pr = 0.0
        self._last_x = x
        return QpResult(x, self.name, status, iters, pr, dr, z, y, z_box)

    def _solve_daqp_box(self, problem: QpProblem, n: int) -> QpResult:
        """:meth:`_solve_daqp_native` of a box-only problem (the same call and warm start), then
        :meth:`_check_box`."""
        daqp = self._daqp
        if daqp is None:
            import daqp

            self._daqp = daqp
        buf = self._daqp_buffers.get((n, 0, 0))
        if buf is None:
            buf = self._daqp_buffers[(n, 0, 0)] = (
                np.empty((0, n)),
                np.empty(n),
                np.empty(n),
                np.zeros(n, dtype=np.intc),
            )
        dual = self._last_dual
        if dual is not None and dual.shape != (n,):
            dual = None
        x, _, exitflag, info = daqp.solve(
            problem.H, problem.c, buf[0], problem.upper, problem.lower, buf[3], dual_start=dual
        )
        found = exitflag > 0
        lam = info["lam"]
        # warm start only from an active set: a dual start of zeros costs ~1 µs and saves nothing
        self._last_dual = lam if found and lam.any() else None
        status = "solved" if exitflag == 1 else f"exitflag {exitflag}"
        if not found or x is None:
            self._fail(problem, status, {"iterations": info["iterations"]})
        return self._check_box(problem, x, lam[:n], status, info["iterations"])

    def _check_box(
        self, problem: QpProblem, x: np.ndarray, z_box: np.ndarray, status: str, iters: int
    ) -> QpResult:
        """The checks of :meth:`solve` on a native solution of a box-only problem (no G, no A,
        no slack): the same tests in the same order, inlined (the per-tick case)."""
        lo, up, c = problem.lower, problem.upper, problem.c
        # _box_violation (NaN for a non-finite x)
        r = float(_MAX(np.maximum(lo - x, x - up)))
        box = max(r, 0.0) if math.isfinite(r) else math.nan
        # dual_residual: |H x + c + z_box|_inf
        g = problem.H.dot(x)
        g += c
        g += z_box
        dr = float(_MAX(np.abs(g, out=g)))
        x = x.copy() if x.dtype == np.float64 else np.array(x, dtype=float)
        p_tol, d_tol = self.primal_tol, self.dual_tol
        dual_scale = 1.0 if dr <= d_tol else 1.0 + max(map(abs, c.tolist()))
        box_scale = 1.0 if box <= p_tol or box != box else 1.0 + max(map(abs, x.tolist()))
        if not (box <= p_tol * box_scale and dr <= d_tol * dual_scale):  # also catches NaN
            self._fail(
                problem,
                f"{status}, residual check failed",
                {
                    "iterations": iters,
                    "primal_residual": box,
                    "dual_residual": dr,
                    "dual_scale": 1.0 + max(map(abs, c.tolist())),
                },
            )
        pr = box
        if box > 0.0:  # project onto the box
            np.maximum(x, lo, out=x)
            np.minimum(x, up, out=x)
            pr = 0.0
        self._last_x = x
        return QpResult(x, self._name, status, iters, pr, dr, None, None, z_box)

    def _fail(self, problem: QpProblem, status: str, details: dict[str, Any]) -> None:
        self.n_failures += 1
        details = dict(details)
        details.update(
            solver=self.name,
            settings=asdict(self.osqp_settings) if self.solver == "osqp" else self._solver_kwargs(),
            primal_tol=self.primal_tol,
            dual_tol=self.dual_tol,
        )
        # A failed workspace may hold a bad warm start: rebuild it next time.
        self._workspaces.clear()
        self._last_dual = None
        raise QpSolveError(
            f"QP solver {self.name!r} failed: {status}", problem.copy(), self.name, status, details
        )


def _cover_slacks(x: np.ndarray, p: QpProblem, slack_rows: Sequence[tuple[int, np.ndarray]]) -> None:
    """Raise each slack ``x[var]`` (in place) just enough that its rows ``G x - σ <= h`` hold
    (never above its upper bound)."""
    gx = p.G @ x - p.h
    for var, idx in slack_rows:
        over = float(_MAX(gx[idx]))
        if over > 0.0:
            x[var] += over
            if p.upper is not None and x[var] > p.upper[var]:
                x[var] = p.upper[var]


def _with_anchor(p: QpProblem) -> QpProblem:
    """``p`` with the anchor variable of :class:`_OsqpWorkspace` appended (last G row: s <= 0)."""
    n = p.c.shape[0]
    h_mat = np.zeros((n + 1, n + 1))
    h_mat[:n, :n] = p.H
    h_mat[n, n] = 1.0
    row = np.zeros((1, n + 1))
    row[0, n] = 1.0
    g = row if p.G is None else np.vstack([np.hstack([p.G, np.zeros((p.G.shape[0], 1))]), row])
    h = np.zeros(1) if p.h is None else np.append(p.h, 0.0)
    a = None if p.A is None else np.hstack([p.A, np.zeros((p.A.shape[0], 1))])
    lo = None if p.lower is None else np.append(p.lower, -np.inf)
    up = None if p.upper is None else np.append(p.upper, np.inf)
    return QpProblem(h_mat, np.append(p.c, -1.0), g, h, a, p.b, lo, up)
