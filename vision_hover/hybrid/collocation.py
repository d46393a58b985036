"""Direct collocation for the reference-maneuver problem of Section 5.3.2.

    min_{x(.), u(.), t_f}  t_f + w_u * integral ||u||^2 dt
    s.t. (a) xdot = f(x, u)            (Hermite-Simpson defects on N nodes)
         (b) u_lo <= u <= u_hi
         (c) chi_eps(x, u, t) >= 0     (path constraints at the nodes)
         (d) psi_eps(x(t_f), u(t_f)) >= 0

The thesis used DIDO (Legendre pseudo-spectral, <= 20 nodes). We transcribe with
compressed Hermite-Simpson on a uniform grid (trapezoidal quadrature of ||u||^2) and
solve the NLP with one of two solvers:

- ``ipopt`` (default): CasADi builds the NLP symbolically (SX; exact first and second
  derivatives) and ``nlpsol`` runs IPOPT (interior point, MUMPS), as shipped in the
  CasADi wheel. A solve that does not end in ``Solve_Succeeded`` is restarted from a
  longer guessed t_f (x1.5, x2.25); the last attempt's status is reported.
- ``slsqp``: SciPy's SLSQP with finite-difference Jacobians, in two phases (a feasible
  point at the guessed t_f, then the free-t_f optimum from it). Kept for comparison
  (docs/chapter5.md); when phase 2 fails the phase-1 point is returned, marked failed.

``success`` is the solver's own convergence (IPOPT ``Solve_Succeeded``; SLSQP exit 0 of
the free-t_f phase) *and* an independent check of the returned nodes: defects below
``FEAS_TOL`` and every inequality above ``-FEAS_TOL``. ``f``, ``path``, ``terminal`` and
``initial`` take node tables X (N x nx), U (N x nu) and times t (N) as numpy arrays or
CasADi SX (``elementwise``) and return N x k tables (1 x k for terminal / initial).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from vision_hover.hybrid.elementwise import symbolic

Array = np.ndarray
Dyn = Callable[[Array, Array], Array]

SOLVERS = ("ipopt", "slsqp")
FEAS_TOL = 1e-6
# IPOPT quiet and deterministic; no code generation (CasADi's virtual machine evaluates).
IPOPT_OPTIONS: dict[str, Any] = {
    "print_time": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-8,
    "ipopt.constr_viol_tol": 1e-8,
    "ipopt.max_iter": 1000,
    "ipopt.honor_original_bounds": "yes",  # the returned nodes lie inside the bounds, not 1e-8 outside
    "ipopt.linear_solver": "mumps",
}
IPOPT_OK = ("Solve_Succeeded",)
TF_STRETCH = (1.0, 1.5, 2.25)


@dataclass(frozen=True)
class OcpProblem:
    """A transcribable optimal control problem (Section 5.3.2)."""

    f: Dyn
    x0: Array
    u_lo: Array
    u_hi: Array
    path: Callable[[Array, Array, Array], Array] | None
    terminal: Callable[[Array, Array], Array]
    tf_bounds: tuple[float, float]
    x_guess: Array
    u_guess: Array
    tf_guess: float
    w_u: float = 1.0
    x_lo: Array | None = None
    x_hi: Array | None = None
    fix_u0: Array | None = None
    initial: Callable[[Array, Array], Array] | None = None


@dataclass(frozen=True)
class OcpSolution:
    """Nodes of the solution, its final time, solver status and wall time [s]."""

    t: Array
    x: Array
    u: Array
    success: bool
    status: str
    solve_time_s: float
    max_defect: float
    min_path: float
    min_terminal: float
    solver: str = "ipopt"
    iterations: int = 0


def _hs_defects(f: Dyn, X, U, h):
    """Compressed Hermite-Simpson defects between consecutive nodes ((N-1) x nx)."""
    F = f(X, U)
    Xc = 0.5 * (X[:-1, :] + X[1:, :]) + h / 8.0 * (F[:-1, :] - F[1:, :])
    Uc = 0.5 * (U[:-1, :] + U[1:, :])
    Fc = f(Xc, Uc)
    return X[1:, :] - X[:-1, :] - h / 6.0 * (F[:-1, :] + 4.0 * Fc + F[1:, :])


def _flat(a) -> Array | ca.SX:
    """Row-major flattening (node by node) for numpy and CasADi alike."""
    return ca.vec(a.T) if symbolic(a) else np.ravel(np.asarray(a, float))


def _cat(parts: list):
    parts = [_flat(a) for a in parts]
    return ca.vertcat(*parts) if symbolic(*parts) else np.concatenate(parts)


class _Transcription:
    """The NLP of ``p`` on ``N`` uniform nodes; z = (X row by row, U row by row, t_f)."""

    def __init__(self, p: OcpProblem, N: int) -> None:
        self.p, self.N = p, N
        self.nx, self.nu = p.x0.size, p.u_lo.size
        self.s = np.linspace(0.0, 1.0, N)
        self.wq = np.full(N, 1.0)
        self.wq[[0, -1]] = 0.5

    def unpack(self, z):
        N, nx, nu = self.N, self.nx, self.nu
        if symbolic(z):
            X = ca.reshape(z[: N * nx], nx, N).T
            U = ca.reshape(z[N * nx: N * nx + N * nu], nu, N).T
            return X, U, z[-1]
        return z[: N * nx].reshape(N, nx), z[N * nx: N * nx + N * nu].reshape(N, nu), float(z[-1])

    def guess(self, tf: float) -> Array:
        p = self.p

        def interp(G: Array) -> Array:
            G = np.atleast_2d(G)
            sg = np.linspace(0.0, 1.0, G.shape[0])
            return np.stack([np.interp(self.s, sg, G[:, j]) for j in range(G.shape[1])], axis=1)

        return np.concatenate([interp(p.x_guess).ravel(), interp(p.u_guess).ravel(), [tf]])

    def times(self, tf):
        return ca.DM(self.s) * tf if symbolic(tf) else self.s * tf

    def cost(self, z):
        _, U, tf = self.unpack(z)
        if symbolic(z):
            return tf + self.p.w_u * tf / (self.N - 1) * ca.dot(ca.DM(self.wq), ca.sum2(U**2))
        return tf + self.p.w_u * tf / (self.N - 1) * float(self.wq @ np.sum(U**2, axis=1))

    def cost_grad(self, z: Array) -> Array:
        N, nx, nu = self.N, self.nx, self.nu
        _, U, tf = self.unpack(z)
        g = np.zeros_like(z)
        g[N * nx: N * nx + N * nu] = (2.0 * self.p.w_u * tf / (N - 1) * self.wq[:, None] * U).ravel()
        g[-1] = 1.0 + self.p.w_u / (N - 1) * float(self.wq @ np.sum(U**2, axis=1))
        return g

    def eq(self, z):
        p = self.p
        X, U, tf = self.unpack(z)
        parts = [_hs_defects(p.f, X, U, tf / (self.N - 1)), X[0, :] - p.x0.reshape(1, -1)]
        if p.fix_u0 is not None:
            parts.append(U[0, :] - p.fix_u0.reshape(1, -1))
        return _cat(parts)

    def ineq_parts(self, z) -> tuple[list, list, list]:
        """(terminal, initial, path) inequality tables, each >= 0 when satisfied."""
        p = self.p
        X, U, tf = self.unpack(z)
        last, first = (X[-1:, :], U[-1:, :]), (X[:1, :], U[:1, :])
        term = [p.terminal(*last)]
        init = [] if p.initial is None else [p.initial(*first)]
        path = [] if p.path is None else [p.path(X, U, self.times(tf))]
        return term, init, path

    def ineq(self, z):
        term, init, path = self.ineq_parts(z)
        return _cat(term + init + path)

    def bounds(self, tf_fixed: float | None = None) -> tuple[Array, Array]:
        p, N = self.p, self.N
        x_lo = np.full(self.nx, -np.inf) if p.x_lo is None else p.x_lo
        x_hi = np.full(self.nx, np.inf) if p.x_hi is None else p.x_hi
        tf_lo, tf_hi = p.tf_bounds if tf_fixed is None else (tf_fixed, tf_fixed)
        lo = np.concatenate([np.tile(x_lo, N), np.tile(p.u_lo, N), [tf_lo]])
        hi = np.concatenate([np.tile(x_hi, N), np.tile(p.u_hi, N), [tf_hi]])
        return lo.astype(float), hi.astype(float)

    def check(self, z: Array) -> tuple[float, float, float]:
        """(max |defect|, min path value, min terminal value) at the nodes ``z``."""
        term, init, path = self.ineq_parts(z)
        min_path = min([float(np.min(a)) for a in init + path], default=np.inf)
        return float(np.max(np.abs(self.eq(z)))), min_path, float(np.min(term[0]))


def _solve_ipopt(tr: _Transcription) -> tuple[Array, str, int]:
    """IPOPT from the guess; restarted from longer guessed t_f while not converged."""
    nz = tr.N * (tr.nx + tr.nu) + 1
    z = ca.SX.sym("z", nz)
    g_eq, g_in = tr.eq(z), tr.ineq(z)
    solver = ca.nlpsol("ocp", "ipopt", {"x": z, "f": tr.cost(z), "g": ca.vertcat(g_eq, g_in)},
                       IPOPT_OPTIONS)
    lbg = np.zeros(g_eq.numel() + g_in.numel())
    ubg = np.concatenate([np.zeros(g_eq.numel()), np.full(g_in.numel(), np.inf)])
    lbx, ubx = tr.bounds()
    iterations = 0
    for stretch in TF_STRETCH:
        tf_try = min(tr.p.tf_guess * stretch, tr.p.tf_bounds[1])
        out = solver(x0=np.clip(tr.guess(tf_try), lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        iterations += int(stats.get("iter_count", 0))
        status = str(stats["return_status"])
        if status in IPOPT_OK:
            break
    return np.asarray(out["x"], float).ravel(), status, iterations


def _coloured_jacobian(fun: Callable[[Array], Array], row_nodes: Array, N: int, nx: int, nu: int
                       ) -> Callable[[Array], Array]:
    """Jacobian of ``fun`` by forward differences, perturbing every other node at once.

    Each constraint row depends on at most two consecutive nodes (``row_nodes``) and on
    t_f, so perturbing one component at all even (then all odd) nodes together is
    unambiguous: 2 (nx + nu) + 1 evaluations instead of N (nx + nu) + 1.
    """
    def var_index(node: Array, comp: int) -> Array:
        return node * nx + comp if comp < nx else N * nx + node * nu + (comp - nx)

    def jac(z: Array) -> Array:
        f0 = fun(z)
        J = np.zeros((f0.size, z.size))
        rows = np.arange(f0.size)
        for comp in range(nx + nu):
            for parity in (0, 1):
                nodes = np.arange(parity, N, 2)
                idx = var_index(nodes, comp)
                h = 1e-7 * np.maximum(1.0, np.abs(z[idx]))
                zp = z.copy()
                zp[idx] += h
                df = fun(zp) - f0
                own = np.where(row_nodes[:, 0] % 2 == parity, row_nodes[:, 0],
                               np.where(row_nodes[:, 1] % 2 == parity, row_nodes[:, 1], -1))
                ok = own >= 0
                step = np.zeros(N)
                step[nodes] = h
                J[rows[ok], var_index(own[ok], comp)] = df[ok] / step[own[ok]]
        h = 1e-7 * max(1.0, abs(z[-1]))
        zp = z.copy()
        zp[-1] += h
        J[:, -1] = (fun(zp) - f0) / h
        return J

    return jac


def _solve_slsqp(tr: _Transcription, maxiter: int = 300) -> tuple[Array, str, int]:
    """Two SLSQP phases: feasible at the guessed t_f, then free t_f from there."""
    N, nx, nu, p = tr.N, tr.nx, tr.nu, tr.p
    z0 = tr.guess(p.tf_guess)
    # which nodes each constraint row depends on (for the coloured finite differences)
    term, init, path = tr.ineq_parts(z0)
    n_term, n_init = np.size(_flat(term[0])), sum(np.size(_flat(a)) for a in init)
    n_path = sum(np.size(_flat(a)) for a in path)
    k = np.arange(N - 1)
    eq_nodes = np.concatenate([np.repeat(np.stack([k, k + 1], 1), nx, axis=0),
                               np.zeros((nx + (nu if p.fix_u0 is not None else 0), 2), int)])
    ineq_nodes = np.concatenate([np.full((n_term, 2), N - 1), np.zeros((n_init, 2), int),
                                 np.repeat(np.arange(N), n_path // N)[:, None].repeat(2, 1)])
    eq_jac = _coloured_jacobian(tr.eq, eq_nodes, N, nx, nu)
    ineq_jac = _coloured_jacobian(tr.ineq, ineq_nodes, N, nx, nu)
    lo, hi = tr.bounds()
    bounds = [(a if np.isfinite(a) else None, b if np.isfinite(b) else None) for a, b in zip(lo, hi, strict=True)]
    constraints = [{"type": "eq", "fun": tr.eq, "jac": eq_jac}, {"type": "ineq", "fun": tr.ineq, "jac": ineq_jac}]
    opts = {"maxiter": maxiter, "ftol": 1e-9}
    scale = 1.0 / max(1.0, tr.cost(z0))
    iterations = 0
    for stretch in TF_STRETCH:
        tf_try = min(p.tf_guess * stretch, p.tf_bounds[1])
        z_try = z0.copy()
        z_try[-1] = tf_try
        feas = minimize(lambda z: 1e-2 * scale * tr.cost(z), z_try,
                        jac=lambda z: 1e-2 * scale * tr.cost_grad(z), method="SLSQP",
                        bounds=[*bounds[:-1], (tf_try, tf_try)], constraints=constraints, options=opts)
        iterations += int(feas.nit)
        if feas.success:
            break
    full = minimize(lambda z: scale * tr.cost(z), feas.x, jac=lambda z: scale * tr.cost_grad(z),
                    method="SLSQP", bounds=bounds, constraints=constraints, options=opts)
    iterations += int(full.nit)
    if full.success:
        return full.x, "Solve_Succeeded", iterations
    if feas.success:
        return feas.x, f"free-t_f phase failed ({full.message}); feasible point at t_f = {tf_try:.3f} s", iterations
    return full.x, f"no feasible point ({feas.message}); free-t_f phase: {full.message}", iterations


def solve_ocp(p: OcpProblem, n_nodes: int = 16, solver: str = "ipopt") -> OcpSolution:
    """Solve ``p`` by Hermite-Simpson collocation on ``n_nodes`` nodes with ``solver``."""
    if solver not in SOLVERS:
        raise ValueError(f"unknown collocation solver {solver!r}; allowed: {', '.join(SOLVERS)}")
    tr = _Transcription(p, n_nodes)
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):  # tiny LAPACK calls: threads only cost spin-up
        z, status, iterations = (_solve_ipopt if solver == "ipopt" else _solve_slsqp)(tr)
    elapsed = time.perf_counter() - t0
    X, U, tf = tr.unpack(z)
    max_defect, min_path, min_terminal = tr.check(z)
    feasible = max_defect <= FEAS_TOL and min_path >= -FEAS_TOL and min_terminal >= -FEAS_TOL
    if status == "Solve_Succeeded" and not feasible:
        status = f"{status}, but constraints violated (defect {max_defect:.1e}, path {min_path:.1e}, " \
                 f"terminal {min_terminal:.1e})"
    return OcpSolution(
        t=np.linspace(0.0, tf, n_nodes), x=X, u=U, success=status == "Solve_Succeeded" and feasible,
        status=status, solve_time_s=elapsed, max_defect=max_defect, min_path=min_path,
        min_terminal=min_terminal, solver=solver, iterations=iterations,
    )
