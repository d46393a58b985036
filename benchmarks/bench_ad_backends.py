"""The Chapter 4 torque law (Lemma 17, the deepest derivatives of the project) on three AD tools.

CasADi (what the project uses: SX graph, ``jtimes``/``jacobian``, a compiled ``Function`` in the
virtual machine or as generated C), JAX (``jax.jvp``/``jax.jacfwd`` under ``jax.jit``, XLA) and
SymPy (``diff``, then ``lambdify`` to numba-compiled Python): per-call cost, the first-call cost
(build + compile), the install size, and what happens without a C compiler.

JAX is not a project dependency: measure it in a throwaway venv (numpy + jax only). The CasADi
side writes random inputs and its outputs; the JAX side reads them, checks that it computes the
same law (relative difference) and times itself:

    .venv/bin/python -m benchmarks.bench_ad_backends casadi /tmp/ch4.npz      # also times SymPy
    /tmp/jaxvenv/bin/python benchmarks/bench_ad_backends.py jax /tmp/ch4.npz

The JAX and SymPy versions below are ports of :mod:`vision_hover.control.path_following` (the
torque law with the default gains, timing law and trigger ``v2w``), written for this comparison
only; the JAX port is checked against the CasADi law on the same inputs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

F = np.diag([1.0, -1.0, -1.0])
# default PathGains, TimingLaw, mass, gravity, J of Section 4.4.1
K2, K3, K4, KA, KB1, KB2, L1, L2 = 3.0, 1.0, 3.0, 20.0, 1.0, 0.05, 1.0, 1.0
SIG_M, SIG_R = 2.0, 1.0
T_K1, T_K3, T_V, BUMP_A, BUMP_B, T_M, WAIT_A, WAIT_B = 1.0, 1.0, 1.0, 0.5, 1.0, 1.0, 0.5, 1.0
MASS, GRAV = 0.08, 9.81
J = np.eye(3) / 100
DT = 1.0 / 250.0


def best_of(f, n: int, repeats: int = 5) -> float:
    """Fastest mean seconds per call of ``f`` over ``repeats`` runs of ``n`` calls."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def casadi_side(out: Path, n_states: int) -> None:
    """Random flat inputs of the project's law, its outputs, and the CasADi timings."""
    import casadi as ca

    from vision_hover.control import compiled
    from vision_hover.control.path_following import OUT, PathGains, build_law, input_layout, parameter_values
    from vision_hover.control.path_following_timing import TimingLaw
    from vision_hover.control.references import horizontal_lemniscate

    t0 = time.perf_counter()
    fn = build_law(PathGains(), TimingLaw(), torque=True)
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    fn_c = compiled.compile_c(fn) if compiled.c_compiler() else None
    compile_s = time.perf_counter() - t0
    params = parameter_values(PathGains(), TimingLaw(), MASS, GRAV, J)
    layout = input_layout(len(params))
    rng = np.random.default_rng(0)
    path = horizontal_lemniscate(1.0)
    X = np.zeros((n_states, layout.size))
    for k in range(n_states):
        x = layout.views(X[k])
        gamma = rng.uniform(0, 8)
        jet = path.derivatives(gamma, 4)
        x["p_W"][...] = F @ jet[0] + rng.normal(size=3) * 0.5
        x["v_W"][...] = F @ jet[1] + rng.normal(size=3) * 0.5
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, a, b, c = q
        x["R_WB"][...] = np.array([[1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w)],
                                   [2 * (a * b + c * w), 1 - 2 * (a * a + c * c), 2 * (b * c - a * w)],
                                   [2 * (a * c - b * w), 2 * (b * c + a * w), 1 - 2 * (a * a + b * b)]])
        x["omega_B"][...] = rng.normal(size=3)
        x["z0"][...] = rng.normal(size=3) * 0.3
        x["gdot"][...] = rng.uniform(0.5, 1.5)
        x["b1"][...] = rng.normal(size=3) * 0.2
        x["b2"][...] = rng.normal(size=3) * 0.2
        x["jet"][...] = jet
        x["dt"][...] = DT
        x["params"][...] = params
    one = compiled.FlatCall(fn)
    one.x[:] = X[0]
    Y = np.array([np.asarray(fn(X[k])).ravel() for k in range(n_states)])
    rows = {"vm": best_of(one, 2000)}
    batch = compiled.BatchCall(fn, n_states)
    rows["vm map / state"] = best_of(lambda: batch(X), 20) / n_states
    if fn_c is not None:
        c1 = compiled.FlatCall(fn_c)
        c1.x[:] = X[0]
        rows["C"] = best_of(c1, 5000)
        cb = compiled.BatchCall(fn_c, n_states)
        rows["C map / state"] = best_of(lambda: cb(X), 50) / n_states
    version = ca.__version__  # type: ignore[attr-defined]  # casadi's bundled stubs omit __version__
    print(f"CasADi {version}: build {build_s:.2f} s, {fn.n_instructions()} instructions; "
          f"C compile {compile_s:.1f} s")
    for name, v in rows.items():
        print(f"  {name:16s} {1e6 * v:8.2f} us per call")
    ix = OUT.index
    np.savez(out, X=X, f_B=Y[:, ix["f_B"]], n_B=Y[:, ix["n_B"]], next=Y[:, ix["next"]])
    sympy_side()


# --------------------------------------------------------------------------- JAX port
def jax_side(path: Path) -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    def sig(s):
        return SIG_M * SIG_R * s / jnp.sqrt(1.0 + SIG_R**2 * s * s)

    def dsig(s):
        q = 1.0 + SIG_R**2 * s * s
        return SIG_M * SIG_R / (q * jnp.sqrt(q))

    def radial(x):
        return SIG_M * SIG_R * x / jnp.sqrt(1.0 + SIG_R**2 * jnp.dot(x, x))

    def psi_of_abs(a, A, B):
        inside = (a > A) & (a < B)
        lam = jnp.where(inside, (2.0 * a - A - B) / (B - A), 0.0)
        middle = 0.5 * (1.0 + jnp.tanh(-lam / (1.0 - lam * lam)))
        return jnp.where(a <= A, 1.0, jnp.where(a >= B, 0.0, middle))

    def dpsi_of_abs(a, A, B):
        inside = (a > A) & (a < B)
        lam = jnp.where(inside, (2.0 * a - A - B) / (B - A), 0.0)
        q = 1.0 - lam * lam
        th = jnp.tanh(-lam / q)
        middle = 0.5 * (1.0 - th * th) * (-(1.0 + lam * lam) / (q * q)) * (2.0 / (B - A))
        return jnp.where(a <= A, 0.0, jnp.where(a >= B, 0.0, middle))

    e3 = jnp.array([0.0, 0.0, 1.0])

    def virtual(z1, z2, z0, dg, gdot, jet):
        p1 = jet[1] + dg * jet[2] + (dg * dg / 2.0) * jet[3]
        p2 = jet[2] + dg * jet[3] + (dg * dg / 2.0) * jet[4]
        s1, ds1 = sig(z1), dsig(z1)
        ustar = -K2 * (z2 + s1) - s1 - ds1 * z2
        sz0 = radial(z0)
        y = -ustar + GRAV * e3 - gdot * gdot * p2 + sz0
        ph = jnp.sqrt(p1[0] * p1[0] + p1[1] * p1[1])
        ct, st = p1[0] / ph, p1[1] / ph
        v = jnp.stack([ct * y[0] + st * y[1], -st * y[0] + ct * y[1], y[2]])
        a2 = jnp.dot(z1, z1)
        far = a2 > WAIT_A**2
        a = jnp.sqrt(jnp.where(far, a2, WAIT_A**2))
        gr_dot = jnp.where(far, T_V * psi_of_abs(a, WAIT_A, WAIT_B), T_V)
        gr_ddot = jnp.where(far, T_V * dpsi_of_abs(a, WAIT_A, WAIT_B) * jnp.dot(z1, z2) / a, 0.0)
        wv = v[2] * ph - v[0] * p1[2]
        trig2 = v[1] * v[1] + wv * wv
        psi = psi_of_abs(jnp.sqrt(jnp.where(trig2 > BUMP_A**2, trig2, BUMP_A**2)), BUMP_A, BUMP_B)
        zg = gdot - gr_dot
        track = -(T_K1 * zg + T_K3 * zg * zg * zg - gr_ddot)
        gdd = (1.0 - psi) * track + psi * (v[0] - T_M) / ph
        pdd = gdot * gdot * p2 + gdd * p1
        Fd = MASS * (-ustar + GRAV * e3 - pdd + sz0)
        Td = jnp.sqrt(jnp.dot(Fd, Fd))
        r3d = Fd / Td
        normal = p1 - jnp.dot(r3d, p1) * r3d
        side = jnp.cross(r3d, p1)
        ok = jnp.sqrt(jnp.dot(side, side)) > 1e-3
        ns = jnp.where(ok, normal, 1.0)
        ss = jnp.where(ok, side, 1.0)
        r1d = jnp.where(ok, normal / jnp.sqrt(jnp.dot(ns, ns)), 0.0)
        r2d = jnp.where(ok, side / jnp.sqrt(jnp.dot(ss, ss)), 0.0)
        return {"Td": Td, "r3d": r3d, "gdd": gdd, "pdd": pdd, "dV": z2 + s1, "r1d": r1d, "r2d": r2d, "ok": ok}

    def rates(vals, z2, gdot, R, b):
        r3 = R[:, 2]
        T = vals["Td"] * jnp.dot(vals["r3d"], r3)
        return (z2, -(T / MASS) * r3 + GRAV * e3 - vals["pdd"] + b, vals["dV"], gdot, vals["gdd"])

    def packed(z1, z2, z0, dg, gdot, R, b1, jet):
        vals = virtual(z1, z2, z0, dg, gdot, jet)

        def frame(z1_, z2_, z0_, dg_, gdot_):
            o = virtual(z1_, z2_, z0_, dg_, gdot_, jet)
            return jnp.concatenate([o["r3d"], o["r1d"]])

        _, d = jax.jvp(frame, (z1, z2, z0, dg, gdot), rates(vals, z2, gdot, R, b1))
        r3d_dot, r1d_dot = d[0:3], d[3:6]
        a = R.T @ jnp.cross(vals["r3d"], r3d_dot)
        c = R.T @ ((vals["Td"] / MASS) * vals["dV"] + K3 * vals["r3d"])
        g4 = -(1.0 / KA) * a - jnp.stack([-c[1], c[0], 0.0])
        return jnp.concatenate([g4[0:2], jnp.stack([jnp.dot(vals["r2d"], r1d_dot), jnp.dot(vals["r2d"], R[:, 0])]),
                                vals["r3d"]])

    def law(x):
        p, v, R, w = F @ x[0:3], F @ x[3:6], F @ x[6:15].reshape(3, 3) @ F, F @ x[15:18]
        z0, gdot, b1, b2 = x[18:21], x[21], x[22:25], x[25:28]
        jet = x[28:43].reshape(5, 3)
        z1, z2 = p - jet[0], v - gdot * jet[1]
        dg = 0.0
        vals = virtual(z1, z2, z0, dg, gdot, jet)
        args = (z1, z2, z0, dg, gdot, R, b1)
        G = packed(*args, jet)
        dG_dz2 = jax.jacfwd(lambda z2_: packed(z1, z2_, z0, dg, gdot, R, b1, jet))(z2)
        r3 = R[:, 2]
        b1dot = -(KB1 / KA) * (dG_dz2[4:7].T @ r3)
        S = jnp.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        _, dG = jax.jvp(lambda z1_, z2_, z0_, dg_, gdot_, R_, b1_: packed(z1_, z2_, z0_, dg_, gdot_, R_, b1_, jet),
                        args, (*rates(vals, z2, gdot, R, b2), R @ S, b1dot))
        z4 = jnp.stack([w[0] / KA + G[0], w[1] / KA + G[1], 0.0])
        rt = R.T @ vals["r3d"]
        tau12 = KA * (-jnp.stack([dG[0], dG[1], 0.0]) + jnp.stack([-rt[1], rt[0], 0.0]) - K4 * z4)
        tau3 = jnp.where(vals["ok"], -L2 * (w[2] - G[2] + L1 * G[3]) + dG[2] - L1 * dG[3], -L2 * w[2])
        tau = jnp.stack([tau12[0], tau12[1], tau3])
        n_T = J @ tau + jnp.cross(w, J @ w)
        T = vals["Td"] * jnp.dot(vals["r3d"], r3)
        nxt = jnp.concatenate([z0 + DT * vals["dV"], jnp.stack([gdot + DT * vals["gdd"]]), b1 + DT * b1dot,
                               b2 + DT * KB2 * (dG_dz2[0:2].T @ z4[0:2])])
        return jnp.concatenate([jnp.stack([0.0, 0.0, T]), F @ n_T, nxt])

    data = np.load(path)
    X = data["X"]
    ref = np.hstack([data["f_B"], data["n_B"], data["next"]])
    t0 = time.perf_counter()
    f = jax.jit(law)
    first = np.asarray(f(jnp.asarray(X[0])))
    compile_s = time.perf_counter() - t0
    Y = np.array([np.asarray(f(jnp.asarray(X[k]))) for k in range(len(X))])
    rel = np.max(np.abs(Y - ref)) / np.max(np.abs(ref))
    x0 = jnp.asarray(X[0])
    one = best_of(lambda: f(x0).block_until_ready(), 2000)
    fv = jax.jit(jax.vmap(law))
    t0 = time.perf_counter()
    fv(jnp.asarray(X)).block_until_ready()
    vcompile = time.perf_counter() - t0
    Xj = jnp.asarray(X)
    per = best_of(lambda: fv(Xj).block_until_ready(), 20) / len(X)
    print(f"JAX {jax.__version__}: jit + first call {compile_s:.1f} s (vmap over {len(X)}: {vcompile:.1f} s); "
          f"max relative difference to CasADi {rel:.1e} ({first.shape[0]} outputs)")
    print(f"  {'jit':16s} {1e6 * one:8.2f} us per call")
    print(f"  {'vmap / state':16s} {1e6 * per:8.2f} us per call")


# --------------------------------------------------------------------------- SymPy
def sympy_side(limit_s: float = 300.0) -> None:
    """How far SymPy gets with the first derivative the law needs (r3d' along the model, inside the rate
    law): expression size and the time to build and differentiate it (the torque law needs the second)."""
    try:
        import sympy as sp
    except ImportError:
        print("SymPy: not installed")
        return
    t0 = time.perf_counter()
    z1, z2, z0 = (sp.Matrix(sp.symbols(f"{n}_0:3", real=True)) for n in ("z1", "z2", "z0"))
    gdot, dg = sp.symbols("gdot dgamma", real=True)
    jet = [sp.Matrix(sp.symbols(f"j{k}_0:3", real=True)) for k in range(5)]
    R = sp.Matrix(3, 3, sp.symbols("R0:9", real=True))
    b = sp.Matrix(sp.symbols("b0:3", real=True))

    def sig(s):
        return s.applyfunc(lambda u: SIG_M * SIG_R * u / sp.sqrt(1 + SIG_R**2 * u * u))

    def dsig(s):
        return s.applyfunc(lambda u: SIG_M * SIG_R / (1 + SIG_R**2 * u * u) ** sp.Rational(3, 2))

    def psi_of_abs(a, A, B):
        lam = (2 * a - A - B) / (B - A)
        return sp.Piecewise((1, a <= A), (0, a >= B), ((1 + sp.tanh(-lam / (1 - lam * lam))) / 2, True))

    def dpsi_of_abs(a, A, B):
        lam = (2 * a - A - B) / (B - A)
        q = 1 - lam * lam
        th = sp.tanh(-lam / q)
        return sp.Piecewise((0, a <= A), (0, a >= B), ((1 - th * th) * (-(1 + lam * lam) / (q * q)) / (B - A), True))

    e3 = sp.Matrix([0, 0, 1])
    p1 = jet[1] + dg * jet[2] + dg**2 / 2 * jet[3]
    p2 = jet[2] + dg * jet[3] + dg**2 / 2 * jet[4]
    s1 = sig(z1)
    ustar = -K2 * (z2 + s1) - s1 - dsig(z1).multiply_elementwise(z2)
    sz0 = SIG_M * SIG_R * z0 / sp.sqrt(1 + SIG_R**2 * z0.dot(z0))
    y = -ustar + GRAV * e3 - gdot**2 * p2 + sz0
    ph = sp.sqrt(p1[0] ** 2 + p1[1] ** 2)
    ct, st = p1[0] / ph, p1[1] / ph
    v = sp.Matrix([ct * y[0] + st * y[1], -st * y[0] + ct * y[1], y[2]])
    a = sp.sqrt(z1.dot(z1))
    gr_dot = T_V * psi_of_abs(a, WAIT_A, WAIT_B)
    gr_ddot = T_V * dpsi_of_abs(a, WAIT_A, WAIT_B) * z1.dot(z2) / a
    wv = v[2] * ph - v[0] * p1[2]
    psi = psi_of_abs(sp.sqrt(v[1] ** 2 + wv**2), BUMP_A, BUMP_B)
    zg = gdot - gr_dot
    gdd = (1 - psi) * (-(T_K1 * zg + T_K3 * zg**3 - gr_ddot)) + psi * (v[0] - T_M) / ph
    Fd = MASS * (-ustar + GRAV * e3 - (gdot**2 * p2 + gdd * p1) + sz0)
    r3d = Fd / sp.sqrt(Fd.dot(Fd))
    built = time.perf_counter() - t0
    T = sp.sqrt(Fd.dot(Fd)) * r3d.dot(R[:, 2])
    z2dot = -(T / MASS) * R[:, 2] + GRAV * e3 - (gdot**2 * p2 + gdd * p1) + b
    wrt = [*z1, *z2, *z0, dg, gdot]
    dirs = [*z2, *z2dot, *(z2 + s1), gdot, gdd]
    t1 = time.perf_counter()
    r3d_dot = []
    for i in range(3):
        r3d_dot.append(sum(sp.diff(r3d[i], q) * d for q, d in zip(wrt, dirs, strict=True)))
        if time.perf_counter() - t1 > limit_s:
            print(f"SymPy {sp.__version__}: r3d and its model derivative, stopped after {limit_s:.0f} s "
                  f"at component {i + 1} of 3 (r3d built in {built:.1f} s)")
            return
    diff_s = time.perf_counter() - t1
    size = sum(sp.count_ops(e) for e in r3d_dot)
    print(f"SymPy {sp.__version__}: r3d built in {built:.1f} s, r3d' (first derivative only) in {diff_s:.1f} s, "
          f"{size} operations before CSE")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("side", choices=("casadi", "jax", "sympy"))
    parser.add_argument("data", type=Path, nargs="?", default=Path("/tmp/ch4_law.npz"))
    parser.add_argument("-n", type=int, default=1000, help="random states")
    args = parser.parse_args(argv)
    if args.side == "casadi":
        casadi_side(args.data, args.n)
    elif args.side == "jax":
        jax_side(args.data)
    else:
        sympy_side()
    return 0


if __name__ == "__main__":
    sys.exit(main())
