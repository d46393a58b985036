"""The two vision plants (world/vision_plant.py): the gimbal as PyBullet's joints behave, the camera pose,
the rigid body against PyBullet's integrator, and the numpy engine in the episode (no PyBullet).

The bound between the engines, derived (docs/rendering.md, "Plant engines"): PyBullet advances its
multibody by semi-implicit Euler (v <- v + dt a(x), p <- p + dt v, w <- w + dt w'(w), R <- R exp(dt w));
with its 0.1 g gimbal links made negligible it IS that integrator of (3.1)-(3.4) to ~1e-9
(:func:`test_pybullet_is_semi_implicit_euler_of_the_rigid_body`). Its global error is first order,
|e| ~ dt t |a'| / 2 (1e-3 relative at 240 Hz here); the numpy kernel (RK4 rates, exponential map with
the Simpson-averaged rate) is second order in the attitude (4e-7 relative at 240 Hz here). So the engines
differ, open loop, by PyBullet's first-order error (halving when dt halves) plus the links' mass
(2e-4 kg: an acceleration of 2e-4 g / m).
"""

from __future__ import annotations

import subprocess
import sys
from typing import cast

import numpy as np
import pybullet as pb
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from vision_hover.errors import VisionHoverError
from vision_hover.geometry.rotations import exp_so3
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.world.gimbal_servo import JOINT_LIMIT_RAD, GimbalSpec
from vision_hover.world.pybullet_plant import PyBulletPlant
from vision_hover.world.rigid_body import RigidBodyParams
from vision_hover.world.vision_plant import NumpyVisionPlant, VisionPlant, camera_pose_of, make_vision_plant

J = np.diag([0.5, 1.0, 1.5])
MASS = 1.3
R0 = Rotation.from_euler("xyz", [35.0, -20.0, 60.0], degrees=True).as_matrix()
MOVING = RigidBodyState(np.array([0.0, 0.0, 10.0]), np.array([0.3, -0.2, 0.1]), R0, np.array([0.4, -0.3, 0.5]))
F_B, N_B = np.array([0.1, -0.2, 14.0]), np.array([0.02, -0.03, 0.01])
LINK_MASS = 2e-4  # the two gimbal links of rendering/quadrotor.urdf, kg


def _both(spec: GimbalSpec, initial: RigidBodyState = MOVING, hz: float = 240.0) -> tuple[VisionPlant, VisionPlant]:
    params = RigidBodyParams(MASS, J)
    return (make_vision_plant("pybullet", params, initial, hz, spec),
            make_vision_plant("numpy", params, initial, hz, spec))


def test_the_joint_limit_is_the_urdfs():
    pl = PyBulletPlant(RigidBodyParams(MASS, J), MOVING)
    try:
        for j in (pl.PAN_JOINT, pl.TILT_JOINT):
            info = pb.getJointInfo(pl.body, j, physicsClientId=pl.client)
            assert (info[8], info[9]) == (-JOINT_LIMIT_RAD, JOINT_LIMIT_RAD)
    finally:
        pl.close()


@settings(max_examples=40, deadline=None)
@given(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0), st.floats(0.01, 2.0))
def test_rate_limit_clips_each_axis_to_max_rate(alpha_dot, beta_dot, max_rate):
    plant = NumpyVisionPlant(RigidBodyParams(MASS, J), MOVING, 240.0, GimbalSpec(max_rate))
    applied = plant.set_gimbal_rates(alpha_dot, beta_dot)
    assert applied == (float(np.clip(alpha_dot, -max_rate, max_rate)), float(np.clip(beta_dot, -max_rate, max_rate)))
    a0 = plant.gimbal_angles()
    plant.step(np.zeros(3), np.zeros(3))
    moved = np.subtract(plant.gimbal_angles(), a0)
    assert np.all(np.abs(moved) <= max_rate * plant.dt * (1 + 1e-12))


def test_gimbal_angles_follow_pybullets_joints_through_the_limits():
    """Random rate commands held for a few steps each, starting near the limits so both angles run into
    them and back: the angles of the two engines agree to rounding (each moves rate * dt per step; past
    +-1.5 rad it returns by 20 % of the overshoot per step), at two physics rates. One exception, measured at
    1000 Hz: a command that reverses a joint held at its limit moves it ~1e-4 rad/s slower in PyBullet for
    that step (its iterative solver still carries the limit's impulse), an offset of ~1e-7 rad (at 240 Hz:
    none, to 1e-12)."""
    for hz in (240.0, 1000.0):
        _follow(hz)


def _follow(hz: float) -> None:
    pl, npl = _both(GimbalSpec(0.6, 1.2, -1.3), hz=hz)
    rng = np.random.default_rng(0)
    hit = set()
    try:
        for k in range(round(12.5 * hz)):
            if k % round(hz / 6) == 0:
                rates = rng.uniform(-0.9, 0.9, 2)
                assert pl.set_gimbal_rates(*rates) == npl.set_gimbal_rates(*rates)
            pl.step(F_B, N_B)
            npl.step(F_B, N_B)
            a_pb, a_np = pl.gimbal_angles(), npl.gimbal_angles()
            assert np.max(np.abs(np.subtract(a_pb, a_np))) < (1e-12 if hz == 240.0 else 1e-6), (k, a_pb, a_np)
            hit |= {(j, np.sign(a)) for j, a in enumerate(a_np) if abs(a) >= JOINT_LIMIT_RAD - 1e-12}
        assert len(hit) >= 2  # the walk did reach a limit (seed 0 reaches three of the four)
    finally:
        pl.close()


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_camera_pose_equals_pybullets_at_random_angles(seed):
    """At a random base pose and gimbal angles, the numpy plant's camera pose is PyBullet's camera link frame
    to 1e-9 (measured: 3e-16). The frame is read at the link's centre of mass (getLinkState [0], [1]: the URDF
    puts the inertial frame at the link frame). PyBulletPlant.camera_pose reads the "URDF link frame"
    ([4], [5]), which PyBullet derives from that one through a local inertial transform it keeps with ~1e-7
    rounding (single precision): the plants' camera_pose() agree to a few float32 epsilons."""
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=rng).as_matrix()
    p = rng.uniform(-5.0, 5.0, 3)
    alpha, beta = rng.uniform(-JOINT_LIMIT_RAD, JOINT_LIMIT_RAD, 2)
    state = RigidBodyState(p, np.zeros(3), R, np.zeros(3))
    pl, npl = _both(GimbalSpec(0.3, alpha, beta), state)
    try:
        assert pl.gimbal_angles() == npl.gimbal_angles() == (alpha, beta)
        assert isinstance(pl, PyBulletPlant)
        link = pb.getLinkState(pl.body, pl.CAMERA_LINK, computeForwardKinematics=True, physicsClientId=pl.client)
        assert link[2] == (0.0, 0.0, 0.0) and link[3] == (0.0, 0.0, 0.0, 1.0)  # inertial frame = link frame
        p_pb, R_pb = np.array(link[0]), np.array(pb.getMatrixFromQuaternion(link[1])).reshape(3, 3)
        p_np, R_np = npl.camera_pose()
        assert np.allclose(p_np, p_pb, rtol=0, atol=1e-9) and np.allclose(R_np, R_pb, rtol=0, atol=1e-9)
        s = pl.state()  # PyBullet's own (quaternion) base pose: the same formula
        p_ref, R_ref = camera_pose_of(s.p_W, s.R_WB, alpha, beta)
        assert np.allclose(p_ref, p_pb, rtol=0, atol=1e-9) and np.allclose(R_ref, R_pb, rtol=0, atol=1e-9)
        p_plant, R_plant = pl.camera_pose()
        # that frame passes through single precision: a float32 quaternion per transform (each entry of R is
        # quadratic in q, so |dR_ij| <= 4 eps32 per transform; two transforms in the link chain) and float32
        # positions (relative eps32 of |p|); measured over 300 poses: 3.4 eps32 in R, 0.5 eps32 |p| in p
        eps32 = float(np.finfo(np.float32).eps)
        atol_p = 8 * eps32 * max(1.0, float(np.linalg.norm(p)))
        assert np.allclose(p_np, p_plant, rtol=0, atol=atol_p) and np.allclose(R_np, R_plant, rtol=0, atol=8 * eps32)
    finally:
        pl.close()


def _semi_implicit_euler(state: RigidBodyState, dt: float, n: int) -> RigidBodyState:
    p, v, R, w = state.p_W.copy(), state.v_W.copy(), state.R_WB.copy(), state.omega_B.copy()
    g = np.array([0.0, 0.0, -9.81])
    for _ in range(n):
        v = v + dt * (R @ F_B / MASS + g)
        p = p + dt * v
        w = w + dt * np.linalg.solve(J, N_B - np.cross(w, J @ w))
        R = R @ exp_so3(dt * w)
    return RigidBodyState(p, v, R, w)


def _rel(a: RigidBodyState, b: RigidBodyState) -> np.ndarray:
    return np.array([np.linalg.norm(getattr(a, k) - getattr(b, k)) / np.linalg.norm(getattr(b, k))
                     for k in ("p_W", "v_W", "R_WB", "omega_B")])


def test_pybullet_is_semi_implicit_euler_of_the_rigid_body():
    """With the gimbal links' mass made negligible (1e-9 kg), PyBullet under a held wrench and moving gimbal
    is semi-implicit Euler of (3.1)-(3.4) to 1e-6 relative over 2 s (measured: 2e-9)."""
    hz, n = 240.0, 480
    pl = PyBulletPlant(RigidBodyParams(MASS, J), MOVING, hz, GimbalSpec(0.3, 0.1, -0.2))
    try:
        for j in (pl.PAN_JOINT, pl.TILT_JOINT):
            pb.changeDynamics(pl.body, j, mass=1e-9, localInertiaDiagonal=[1e-14] * 3, physicsClientId=pl.client)
        pl.set_gimbal_rates(0.2, -0.1)
        pl.advance(0, n, F_B, N_B)
        assert np.all(_rel(pl.state(), _semi_implicit_euler(MOVING, 1.0 / hz, n)) < 1e-6)
    finally:
        pl.close()


def test_open_loop_engines_differ_by_pybullets_first_order_error():
    """The same held wrench and gimbal rates for 2 s on both engines at 240, 480 and 960 Hz. The numpy plant
    is converged (against itself at 4x the rate: 1e-6 relative, measured 4e-7); the difference to PyBullet is
    e(dt) = C dt + D, D from the links' mass: successive differences halve (first order) and the
    extrapolated D = 2 e(dt/2) - e(dt) is within the links' effect on the velocity, LINK_MASS g t / m."""
    t_end = 2.0
    errors = {}
    for hz in (240.0, 480.0, 960.0):
        pl, npl = _both(GimbalSpec(0.3, 0.1, -0.2), hz=hz)
        fine = NumpyVisionPlant(RigidBodyParams(MASS, J), MOVING, 4 * hz, GimbalSpec(0.3, 0.1, -0.2))
        try:
            n = round(t_end * hz)
            for plant in (pl, npl, fine):
                plant.set_gimbal_rates(0.2, -0.1)
            pl.advance(0, n, F_B, N_B)
            npl.advance(0, n, F_B, N_B)
            fine.advance(0, 4 * n, F_B, N_B)
            assert np.all(_rel(npl.state(), fine.state()) < 1e-6)
            assert pl.gimbal_angles() == pytest.approx(npl.gimbal_angles(), abs=1e-12)
            errors[hz] = pl.state().vector() - npl.state().vector()
        finally:
            pl.close()
    e1, e2, e4 = errors[240.0], errors[480.0], errors[960.0]
    ratio = np.linalg.norm(e1 - e2) / np.linalg.norm(e2 - e4)
    assert 1.9 < ratio < 2.1, ratio
    D_v = np.linalg.norm((2 * e4 - e2)[3:6])
    assert D_v < 1.2 * LINK_MASS * 9.81 * t_end / MASS, D_v
    assert np.linalg.norm(e1[3:6]) > 3 * D_v  # at 240 Hz the integrator dominates the difference


def test_numpy_engine_refuses_renderers_that_need_pybullet():
    from vision_hover.runner import prepare_scenario

    for renderer in ("tiny", "egl", "roi"):
        with pytest.raises(VisionHoverError, match=r"camera\.renderer.*plant\.engine = 'numpy'.*analytic or opencv"):
            prepare_scenario("hover", ["plant.engine=numpy", f"camera.renderer={renderer}"])
    for renderer in ("analytic", "opencv"):
        sets = ["plant.engine=numpy", f"camera.renderer={renderer}"]
        config = cast(VisionScenario, prepare_scenario("hover", sets).config)
        assert config.plant.engine == "numpy"
    assert cast(VisionScenario, prepare_scenario("hover", []).config).plant.engine == "pybullet"


@pytest.mark.parametrize("renderer", ["analytic", "opencv"])
def test_a_numpy_engine_episode_does_not_import_pybullet(renderer):
    """A short numpy-engine vision episode, in a fresh interpreter, never loads PyBullet; the plant's kernel
    holds the one signature its warm-up compiled (no second compilation inside the loop)."""
    probe = (
        "import sys\n"
        "from vision_hover.episode.vision import run_vision_episode\n"
        "from vision_hover.runner import prepare_scenario\n"
        "c = prepare_scenario('hover', ['plant.engine=numpy', 'camera.profile=ci', "
        f"'camera.renderer={renderer}', 'duration=0.2']).config\n"
        "log, timing = run_vision_episode(c, progress=False)\n"
        "assert timing['frames'] > 0\n"
        "from vision_hover.world.vision_plant import advance_kernel\n"
        "assert len(advance_kernel.signatures) == 1, advance_kernel.signatures\n"
        "print(repr(sorted(m for m in sys.modules if m.split('.')[0] == 'pybullet')))\n"
    )
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]", proc.stdout


# --------------------------------------------------------------------------- closed loop, both engines
CLOSED_LOOP_S = 2.0
RUNS = [(seed, False) for seed in range(5)] + [(0, True)]
"""Seeds 0-4, and seed 0 with the initial position moved by 1e-9 m (docs/testing.md)."""


def _hover(engine: str, hz: int, seed: int, perturbed: bool):
    from vision_hover.episode.vision import run_vision_episode
    from vision_hover.episode.vision_metrics import vision_metrics
    from vision_hover.runner import prepare_scenario

    sets = ["camera.profile=ci", "camera.renderer=analytic", f"duration={CLOSED_LOOP_S}", f"plant.engine={engine}",
            f"physics_hz={hz}", "initial.p_W=[8.000000001, 6, 8]" if perturbed else "initial.p_W=[8, 6, 8]"]
    config = cast(VisionScenario, prepare_scenario("hover", sets, seed=seed).config)
    log, timing = run_vision_episode(config, progress=False)
    return log, {**vision_metrics(log, config, timing), "mass": config.vehicle.mass_kg}


def _angles_deg(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    A, B = A.reshape(-1, 3, 3), B.reshape(-1, 3, 3)
    c = (np.einsum("kij,kij->k", A, B) - 1.0) / 2.0  # tr(A^T B) = sum of elementwise products
    return np.rad2deg(np.arccos(np.clip(c, -1.0, 1.0)))


@pytest.mark.closed_loop
@pytest.mark.parametrize(("seed", "perturbed"), RUNS)
def test_the_vision_hover_agrees_on_both_engines(seed, perturbed):
    """The vision hover (ci profile, analytic camera, 2 s) on PyBullet and on the numpy plant, at 240 and 480 Hz.

    Attitude and gimbal: PyBullet's first-order error alone (no model term reaches them), so the
    difference halves with dt (ratio 1.7-2.3; measured 2.05-2.1). Position: PyBullet's first-order error
    plus a dt-independent model difference, the links' extra weight; Richardson's 2 d(480 Hz) - d(240 Hz)
    removes the first-order part and leaves that model part, bounded by the links' weight acting open loop,
    LINK_MASS g T^2 / (2 m) (3.9 mm over the 2 s; the height law works against it). Measured: 2.9-3.0 mm
    (seeds 0-4), the same from 480 and 960 Hz (seed 0: 2.98 mm), while the raw difference at 240 Hz
    (6.8-7.7 mm) is about twice the open-loop Euler estimate dt/2 max|v - v0| that an earlier bound added
    to the link term: the closed loop carries the integrator's error laterally too.
    Metrics: the final position error differs by at most the final position difference (triangle
    inequality); the observer's attitude RMS, the final bias error and the final image-centroid error within
    4x what seeds 0-2 measured over 3 s (0.005 deg, 5e-5 rad/s, 0.013 px)."""
    runs = {(e, hz): _hover(e, hz, seed, perturbed) for e in ("pybullet", "numpy") for hz in (240, 480)}
    d_att, d_gim, d_pos = {}, {}, {}
    for hz in (240, 480):
        (lb, mb), (ln, mn) = runs["pybullet", hz], runs["numpy", hz]
        t, p_b = lb.get("truth.p_W")
        t_n, p_n = ln.get("truth.p_W")
        assert np.array_equal(t, t_n)
        d_att[hz] = _angles_deg(lb.get("truth.R_WB")[1], ln.get("truth.R_WB")[1]).max()
        d_gim[hz] = np.abs(lb.get("truth.gimbal")[1] - ln.get("truth.gimbal")[1]).max()
        d_pos[hz] = (t, p_b - p_n)
        if hz != 240:
            continue
        dp = np.linalg.norm(p_b - p_n, axis=1)
        assert abs(mb["position_error_final_m"] - mn["position_error_final_m"]) <= dp[-1] + 1e-12
        assert abs(mb["attitude_error_rms_deg"] - mn["attitude_error_rms_deg"]) < 0.02
        assert abs(mb["bias_error_final_rad_s"] - mn["bias_error_final_rad_s"]) < 2e-4
        assert abs(mb["centroid_image_error_final_px"] - mn["centroid_image_error_final_px"]) < 0.05
        assert mb["landmarks_visible_fraction"] == mn["landmarks_visible_fraction"]
    (t240, d240), (t480, d480) = d_pos[240], d_pos[480]
    # the truth rows are stamped at the events' physics steps, which differ between the rates: the
    # difference (a smooth signal) is interpolated to the 240 Hz stamps
    d480_at = np.column_stack([np.interp(t240, t480, d480[:, k]) for k in range(3)])
    model_part = np.linalg.norm(2.0 * d480_at - d240, axis=1).max()
    link_weight = LINK_MASS * 9.81 * CLOSED_LOOP_S**2 / (2 * mn["mass"])
    assert model_part < link_weight, (model_part, link_weight)
    assert np.linalg.norm(d480, axis=1).max() < np.linalg.norm(d240, axis=1).max()
    assert 1.7 < d_att[240] / d_att[480] < 2.3, d_att
    assert 1.7 < d_gim[240] / d_gim[480] < 2.3, d_gim
