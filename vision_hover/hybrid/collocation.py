"""Direct collocation for the reference-maneuver problem of Section 5.3.2.

    min_{x(.), u(.), t_f}  t_f + w_u * integral ||u||^2 dt
    s.t. (a) xdot = f(x, u)            (Hermite-Simpson defects on N nodes)
         (b) u_lo <= u <= u_hi
         (c) chi_eps(x, u, t) >= 0     (path constraints at the nodes)
         (d) psi_eps(x(t_f), u(t_f)) >= 0

The thesis used DIDO (Legendre pseudo-spectral, <= 20 nodes); we transcribe with
compressed Hermite-Simpson on a uniform grid and solve with SciPy's SLSQP in two
phases: a feasible point at the guessed t_f, then the free-t_f optimum from it (the
feasible point is returned when the second phase fails: a feasible suboptimal
maneuver, as the thesis used). ``f``,
``path`` and ``terminal`` are vectorised over the nodes (arrays of shape (N, .)).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

Array = np.ndarray
Dyn = Callable[[Array, Array], Array]


@dataclass(frozen=True)
class OcpProblem:
    """A transcribed-able optimal control problem (Section 5.3.2)."""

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


@dataclass(frozen=True)
class OcpSolution:
    """Nodes of the solution, its final time, solver status and wall time [s]."""

    t: Array
    x: Array
    u: Array
    success: bool
    message: str
    solve_time_s: float
    max_defect: float
    min_path: float
    min_terminal: float


def _hs_defects(f: Dyn, X: Array, U: Array, h: float) -> Array:
    """Compressed Hermite-Simpson defects between consecutive nodes."""
    F = f(X, U)
    Xc = 0.5 * (X[:-1] + X[1:]) + h / 8.0 * (F[:-1] - F[1:])
    Uc = 0.5 * (U[:-1] + U[1:])
    Fc = f(Xc, Uc)
    return X[1:] - X[:-1] - h / 6.0 * (F[:-1] + 4.0 * Fc + F[1:])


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


def solve_ocp(p: OcpProblem, n_nodes: int = 16, maxiter: int = 300) -> OcpSolution:
    """Solve ``p`` by Hermite-Simpson collocation on ``n_nodes`` nodes with SLSQP."""
    N = n_nodes
    nx, nu = p.x0.size, p.u_lo.size
    s_guess = np.linspace(0.0, 1.0, N)

    def interp(G: Array) -> Array:
        G = np.atleast_2d(G)
        sg = np.linspace(0.0, 1.0, G.shape[0])
        return np.stack([np.interp(s_guess, sg, G[:, j]) for j in range(G.shape[1])], axis=1)

    z0 = np.concatenate([interp(p.x_guess).ravel(), interp(p.u_guess).ravel(), [p.tf_guess]])

    def unpack(z: Array) -> tuple[Array, Array, float]:
        X = z[: N * nx].reshape(N, nx)
        U = z[N * nx: N * nx + N * nu].reshape(N, nu)
        return X, U, float(z[-1])

    wq = np.full(N, 1.0)
    wq[[0, -1]] = 0.5

    def cost(z: Array) -> float:
        _, U, tf = unpack(z)
        return tf + p.w_u * tf / (N - 1) * float(wq @ np.sum(U**2, axis=1))

    def cost_grad(z: Array) -> Array:
        _, U, tf = unpack(z)
        g = np.zeros_like(z)
        g[N * nx: N * nx + N * nu] = (2.0 * p.w_u * tf / (N - 1) * wq[:, None] * U).ravel()
        g[-1] = 1.0 + p.w_u / (N - 1) * float(wq @ np.sum(U**2, axis=1))
        return g

    def eq(z: Array) -> Array:
        X, U, tf = unpack(z)
        parts = [_hs_defects(p.f, X, U, tf / (N - 1)).ravel(), X[0] - p.x0]
        if p.fix_u0 is not None:
            parts.append(U[0] - p.fix_u0)
        return np.concatenate(parts)

    def ineq(z: Array) -> Array:
        X, U, tf = unpack(z)
        parts = [np.atleast_1d(p.terminal(X[-1:], U[-1:])).ravel()]
        if p.path is not None:
            parts.append(np.asarray(p.path(X, U, s_guess * tf)).ravel())
        return np.concatenate(parts)

    # which nodes each constraint row depends on (for the coloured finite differences)
    z_probe = z0.copy()
    n_term = np.atleast_1d(p.terminal(*[a[-1:] for a in unpack(z_probe)[:2]])).size
    n_path = ineq(z_probe).size - n_term
    k = np.arange(N - 1)
    eq_nodes = np.concatenate([np.repeat(np.stack([k, k + 1], 1), nx, axis=0),
                               np.zeros((nx + (nu if p.fix_u0 is not None else 0), 2), int)])
    ineq_nodes = np.concatenate([np.full((n_term, 2), N - 1),
                                 np.repeat(np.arange(N), n_path // N)[:, None].repeat(2, 1)])
    eq_jac = _coloured_jacobian(eq, eq_nodes, N, nx, nu)
    ineq_jac = _coloured_jacobian(ineq, ineq_nodes, N, nx, nu)

    x_lo = np.full(nx, -np.inf) if p.x_lo is None else p.x_lo
    x_hi = np.full(nx, np.inf) if p.x_hi is None else p.x_hi
    bounds = ([(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
               for lo, hi in zip(np.tile(x_lo, N), np.tile(x_hi, N), strict=True)]
              + list(zip(np.tile(p.u_lo, N), np.tile(p.u_hi, N), strict=True)) + [p.tf_bounds])
    t0 = time.perf_counter()
    constraints = [{"type": "eq", "fun": eq, "jac": eq_jac}, {"type": "ineq", "fun": ineq, "jac": ineq_jac}]
    opts = {"maxiter": maxiter, "ftol": 1e-9}
    scale = 1.0 / max(1.0, cost(z0))
    with threadpool_limits(limits=1, user_api="blas"):  # tiny LAPACK calls: threads only cost spin-up
        # phase 1: a feasible point at the guessed duration (the cost only regularises);
        # longer durations are tried when the guess is too short to be feasible
        for stretch in (1.0, 1.5, 2.25):
            tf_try = min(p.tf_guess * stretch, p.tf_bounds[1])
            z_try = z0.copy()
            z_try[-1] = tf_try
            feas = minimize(lambda z: 1e-2 * scale * cost(z), z_try,
                            jac=lambda z: 1e-2 * scale * cost_grad(z), method="SLSQP",
                            bounds=[*bounds[:-1], (tf_try, tf_try)], constraints=constraints,
                            options=opts)
            if feas.success:
                break
        # phase 2: free t_f, full cost, from the feasible point; keep phase 1 if it fails
        full = minimize(lambda z: scale * cost(z), feas.x, jac=lambda z: scale * cost_grad(z),
                        method="SLSQP", bounds=bounds, constraints=constraints, options=opts)
    res = full if (full.success or not feas.success) else feas
    elapsed = time.perf_counter() - t0
    X, U, tf = unpack(res.x)
    path_vals = (np.asarray(p.path(X, U, s_guess * tf)).ravel() if p.path is not None
                 else np.array([np.inf]))
    return OcpSolution(
        t=np.linspace(0.0, tf, N), x=X, u=U, success=bool(res.success), message=str(res.message),
        solve_time_s=elapsed, max_defect=float(np.max(np.abs(eq(res.x)))),
        min_path=float(np.min(path_vals)),
        min_terminal=float(np.min(p.terminal(X[-1:], U[-1:]))),
    )
