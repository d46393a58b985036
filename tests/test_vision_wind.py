"""Wind on the vision plants (scenario section ``wind``, :class:`vision_hover.scenarios.sections.WindConfig`,
:class:`vision_hover.world.gust.GustForce`; docs/rendering.md, "Wind").

Open loop, each plant against its own integrator's exact answer for a world force held over each step: the numpy
plant (Simpson on translation) gives v_n = dt sum a_k and p_n = sum (dt v_k + dt^2 a_k / 2) for a_k = F_k / m;
PyBullet (semi-implicit Euler) the same v_n for its multibody's mass m + LINK_MASS (the gimbal links) and
p_n = dt sum v_(k+1), so beyond the ratio of the masses the engines' positions differ by exactly dt (v_n - v_0) / 2.
The wind then reaches the episode's truth log as drawn from the seed, and a windless scenario flies the loop it
flew before wind existed.
"""

from __future__ import annotations

import itertools
import math
from typing import cast

import numpy as np
import pytest

from vision_hover import api
from vision_hover.episode.vision import run_vision_episode
from vision_hover.errors import VisionHoverError
from vision_hover.messages import RigidBodyState
from vision_hover.randomness import rng_for
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.sections import WindConfig, WindGustConfig
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.signal_log import SignalLog
from vision_hover.world.gimbal_servo import GimbalSpec
from vision_hover.world.gust import gust_factor
from vision_hover.world.rigid_body import RigidBodyParams
from vision_hover.world.vision_plant import NumpyVisionPlant, advance_wind_kernel, make_vision_plant

MASS, J, HZ, G = 1.3, np.diag([0.5, 1.0, 1.5]), 240.0, 9.81
DT = 1.0 / HZ
LINK_MASS = 2e-4  # the two gimbal links of rendering/quadrotor.urdf, kg (tests/test_vision_plant.py)
AT_REST = RigidBodyState.at_rest((0.0, 0.0, 0.0))  # free flight: neither plant has a ground here
QUICK = ["camera.renderer=analytic", "plant.engine=numpy"]


def _fly(engine: str, forces: np.ndarray | None, n: int, thrust: float, initial: RigidBodyState = AT_REST,
         f_B: np.ndarray | None = None, n_B: np.ndarray | None = None) -> RigidBodyState:
    """``n`` steps of a plant of ``engine`` with ``forces`` (None: no wind) and a held wrench (default: hover
    thrust ``thrust`` along body z, no torque), advanced over a few uneven hold intervals."""
    plant = make_vision_plant(engine, RigidBodyParams(MASS, J), initial, HZ, GimbalSpec(0.3, 0.0, 0.0), forces)
    f = np.array([0.0, 0.0, thrust]) if f_B is None else f_B
    tq = np.zeros(3) if n_B is None else n_B
    try:
        for i0, i1 in itertools.pairwise([0, n // 7, n // 3, n // 3 + 1, n]):
            plant.advance(i0, i1, f, tq)
        return plant.state()
    finally:
        plant.close()


def test_a_constant_wind_accelerates_the_numpy_plant_by_f_over_m():
    """Hover thrust m g cancels gravity exactly; the wind alone accelerates the body: v = F t / m, p = F t^2 / 2m."""
    F, n = np.array([0.3, -0.2, 0.1]), 480
    s = _fly("numpy", np.tile(F, (n, 1)), n, MASS * G)
    t = n * DT
    np.testing.assert_allclose(s.v_W / t, F / MASS, rtol=1e-13)
    np.testing.assert_allclose(s.p_W - AT_REST.p_W, F / MASS * t * t / 2, rtol=1e-12)
    assert np.array_equal(s.R_WB, np.eye(3)) and not s.omega_B.any()  # a force at the centre of mass: no turn


def test_a_constant_wind_accelerates_the_pybullet_plant_by_f_over_its_mass():
    """PyBullet's multibody weighs m + LINK_MASS (hover thrust: (m + LINK_MASS) g) and takes the force at the base's
    centre of mass in the world frame: a = F / (m + LINK_MASS). The force acts off the multibody's centre of mass
    (the links hang below), so it also turns the body a little, a tilt growing as t^2 (measured: 4e-10 relative
    after one step, 5e-7 after 24, 3e-6 after 60); over 0.1 s the acceleration is F / (m + LINK_MASS) to 1e-6."""
    F, n = np.array([0.3, -0.2, 0.1]), 24
    s = _fly("pybullet", np.tile(F, (n, 1)), n, (MASS + LINK_MASS) * G)
    t = n * DT
    np.testing.assert_allclose(s.v_W / t, F / (MASS + LINK_MASS), rtol=1e-6)
    assert abs(s.v_W[0] / t / (F[0] / MASS) - 1) > 1e-4  # the links' mass shows: the check sees 1.5e-4


def test_the_two_plants_agree_under_the_same_gusty_wind():
    """A wind with a gust and turbulence over 0.5 s, level hover: each plant against the exact answer of its
    integrator, and the two engines against each other (velocities in the ratio of their masses, positions apart by
    exactly that ratio times dt v_n / 2 beyond it). PyBullet within the wind's turn of its multibody (above:
    about 1e-5 of v after 0.5 s)."""
    gust = WindGustConfig(force_W=(0.0, 0.5, 0.0), start_s=0.05, rise_s=0.1, duration_s=0.15, fall_s=0.1,
                          turbulence_fraction=0.3, turbulence_time_s=0.05)
    n = 120
    forces = WindConfig(force_W=(0.2, 0.1, 0.0), gust=gust).forces(DT, n, rng_for(0, "wind"))
    assert forces is not None and np.ptp(forces[:, 2]) > 0  # turbulence on every world axis
    a_np, a_pb = forces / MASS, forces / (MASS + LINK_MASS)
    v_k = np.vstack([np.zeros(3), np.cumsum(DT * a_np, axis=0)])
    p_np = (DT * v_k[:-1] + DT * DT / 2 * a_np).sum(axis=0)
    v_pb_k = np.cumsum(DT * a_pb, axis=0)
    p_pb = DT * v_pb_k.sum(axis=0)

    s_np = _fly("numpy", forces, n, MASS * G)
    s_pb = _fly("pybullet", forces, n, (MASS + LINK_MASS) * G)
    scale = np.abs(v_k[-1]).max()
    np.testing.assert_allclose(s_np.v_W, v_k[-1], rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(s_np.p_W, p_np, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(s_pb.v_W, v_pb_k[-1], rtol=0, atol=3e-5 * scale)
    np.testing.assert_allclose(s_pb.p_W, p_pb, rtol=0, atol=3e-5 * scale * n * DT)
    r = MASS / (MASS + LINK_MASS)  # the engines' accelerations differ by their masses
    np.testing.assert_allclose(s_pb.v_W, r * s_np.v_W, rtol=0, atol=3e-5 * scale)
    np.testing.assert_allclose(s_pb.p_W - r * s_np.p_W, r * DT * s_np.v_W / 2, rtol=0, atol=3e-5 * scale * n * DT)
    assert np.linalg.norm(DT * s_np.v_W / 2) > 10 * 3e-5 * scale * n * DT  # the integrators' difference shows


def test_a_zero_wind_through_the_wind_path_is_the_windless_plant_bit_for_bit():
    """A rotating, moving body under a held wrench: a world force of zeros on every step (the wind's kernel) gives
    the numpy plant's windless states (the windless kernel) bit for bit; PyBullet skips zero rows."""
    R0 = np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0.0], [0.48, 0.64, 0.6]])
    moving = RigidBodyState(np.array([0.0, 0.0, 10.0]), np.array([0.3, -0.2, 0.1]), R0, np.array([0.4, -0.3, 0.5]))
    f_B, n_B = np.array([0.1, -0.2, 14.0]), np.array([0.02, -0.03, 0.01])
    n = 300
    for engine in ("numpy", "pybullet"):
        windless = _fly(engine, None, n, 0.0, moving, f_B, n_B).vector()
        zero = _fly(engine, np.zeros((n, 3)), n, 0.0, moving, f_B, n_B).vector()
        assert np.array_equal(windless, zero), engine
        assert not np.array_equal(windless, _fly(engine, np.full((n, 3), 1e-3), n, 0.0, moving, f_B, n_B).vector())


def test_a_plant_refuses_steps_beyond_its_wind():
    plant = NumpyVisionPlant(RigidBodyParams(MASS, J), AT_REST, HZ, world_force=np.zeros((10, 3)))
    with pytest.raises(ValueError, match=r"steps 5\.\.11: the world force is given for steps 0\.\.9"):
        plant.advance(5, 12, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"world_force must be \(steps, 3\)"):
        NumpyVisionPlant(RigidBodyParams(MASS, J), AT_REST, HZ, world_force=np.zeros(3))


def _profile(t: np.ndarray, start: float, rise: float, hold: float, fall: float) -> np.ndarray:
    """The gust's mean profile written out independently: 0, a ramp up, 1, a ramp down, 0."""
    up = np.clip((t - start) / rise, 0.0, 1.0)
    down = np.clip((t - start - rise - hold) / fall, 0.0, 1.0)
    return np.where(t < start, 0.0, up - down)


def test_the_gust_profile_enters_the_force_as_gust_factor_says():
    wind = WindConfig(force_W=(0.3, 0.0, 0.0), start_s=0.25,
                      gust=WindGustConfig(force_W=(0.0, -0.4, 0.2), start_s=1.0, rise_s=0.5, duration_s=2.0,
                                          fall_s=1.0))
    n = round(6.0 / DT)
    forces = wind.forces(DT, n, rng_for(0, "wind"))
    assert forces is not None
    t = np.arange(n) * DT
    base = np.where(t >= 0.25, 1.0, 0.0)[:, None] * np.array([0.3, 0.0, 0.0])
    expect = base + _profile(t, 1.0, 0.5, 2.0, 1.0)[:, None] * np.array([0.0, -0.4, 0.2])
    np.testing.assert_allclose(forces, expect, rtol=0, atol=1e-15)
    assert wind.gust is not None
    settings = wind.gust.settings_for(np.array(wind.gust.force_W))
    k = np.array([gust_factor(ti, settings) for ti in t])
    assert np.array_equal(forces, base + k[:, None] * np.array([0.0, -0.4, 0.2]))  # the function, bit for bit
    assert WindConfig().forces(DT, n, rng_for(0, "wind")) is None  # no wind: no force array at all


def test_the_turbulence_is_the_gauss_markov_process_it_is_declared():
    """Held gust, 20 % turbulence, 0.1 s correlation, 400 s (4000 correlation times): per axis the standard
    deviation is 0.2 |mean| and the correlation after 0.1 s is 1/e, each within 10 % (sampling error ~2 %); it is
    zero outside the gust."""
    mean = np.array([0.3, -0.4, 0.0])
    wind = WindConfig(gust=WindGustConfig(force_W=(0.3, -0.4, 0.0), start_s=1.0, turbulence_fraction=0.2,
                                          turbulence_time_s=0.1))
    n = round(401.0 / DT)
    forces = wind.forces(DT, n, rng_for(3, "wind"))
    assert forces is not None
    t = np.arange(n) * DT
    assert not forces[t < 1.0].any()
    turb = forces[t >= 1.0] - mean
    sigma, lag = 0.2 * np.linalg.norm(mean), round(0.1 / DT)
    for j in range(3):
        x = turb[:, j]
        assert x.std() == pytest.approx(sigma, rel=0.1)
        rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
        assert rho == pytest.approx(math.exp(-1.0), rel=0.1)


WINDY = [*QUICK, "duration=2", "wind.gust.start_s=0.5", "wind.gust.duration_s=0.5"]


def _episode(name: str, sets: list[str], seed: int = 0) -> tuple[VisionScenario, SignalLog]:
    config = cast(VisionScenario, prepare_scenario(name, sets, seed).config)
    log, _ = run_vision_episode(config, progress=False)
    return config, log


def test_the_wind_reaches_the_truth_log_as_drawn_from_the_seed():
    """truth.f_W_ext holds the force of every physics step, the draws of stream 'wind' of the seed; the same seed
    gives the same log bytes, another seed other turbulence."""
    config, log = _episode("hover-wind", WINDY)
    t, f = log.get("truth.f_W_ext")
    dt = 1.0 / config.physics_hz
    n = round(config.duration / dt)
    assert np.array_equal(t, np.arange(n) * dt)
    drawn = config.wind.forces(dt, n, rng_for(config.seed, "wind"))
    assert drawn is not None and np.array_equal(f, drawn)
    assert f[t >= 1.0].std(axis=0).min() > 0  # the gust's turbulence, on every axis
    assert np.array_equal(f[t < 0.5], np.tile([0.3, 0.0, 0.0], ((t < 0.5).sum(), 1)))  # before it: the constant part
    _, again = _episode("hover-wind", WINDY)
    assert set(again.names()) == set(log.names())
    for name in log.names():
        assert np.array_equal(log.get(name)[0], again.get(name)[0]) and np.array_equal(log.get(name)[1],
                                                                                       again.get(name)[1]), name
    _, other = _episode("hover-wind", WINDY, seed=1)
    assert not np.array_equal(other.get("truth.f_W_ext")[1], f)
    assert len(advance_wind_kernel.signatures) == 1, advance_wind_kernel.signatures  # compiled once, before the loop


def test_windless_hover_wind_is_the_hover_loop_bit_for_bit():
    """hover-wind with its wind set to zero flies hover (ci) bit for bit and logs no wind; a wind of zeros on every
    step (a gust that starts after the run) changes nothing but adds the channel."""
    sets = [*QUICK, "duration=2"]
    _, hover = _episode("hover", [*sets, "camera.profile=ci"])
    _, windless = _episode("hover-wind", [*sets, "wind.force_W=[0, 0, 0]", "wind.gust=null"])
    _, zeros = _episode("hover-wind", [*sets, "wind.force_W=[0, 0, 0]", "wind.gust.start_s=100"])
    assert "truth.f_W_ext" not in windless.names()
    assert not zeros.get("truth.f_W_ext")[1].any()
    assert set(hover.names()) == set(windless.names()) == set(zeros.names()) - {"truth.f_W_ext"}
    for name in hover.names():
        for log in (windless, zeros):
            assert np.array_equal(hover.get(name)[1], log.get(name)[1]), name


@pytest.mark.parametrize("key, value, says", [
    ("wind.force_W", "[1, 2]", "wind.force_W"),
    ("wind.force_W", "[.nan, 0, 0]", "wind.force_W[0]"),
    ("wind.start_s", "-1", "wind.start_s"),
    ("wind.speed_m_s", "3", "wind.speed_m_s"),
    ("wind.gust.turbulence_time_s", "0", "wind.gust.turbulence_time_s"),
    ("wind.gust.rise_s", "-0.5", "wind.gust.rise_s"),
    ("wind.gust", "{force_W: [0, 0, 0], start_s: 1, turbulence_fraction: 0.2}", "wind.gust"),
    ("wind.gust", "{force_W: [0, 1, 0]}", "wind.gust.start_s"),
])
def test_bad_wind_values_are_refused_in_one_line_naming_the_key(key, value, says):
    with pytest.raises(VisionHoverError) as info:
        prepare_scenario("hover-wind", [f"{key}={value}"])
    message = str(info.value)
    assert "\n" not in message and f"'{says}" in message, message


def _static_offset(F: float, config: VisionScenario) -> float:
    """The lateral offset at which the loop of (6.31) holds a constant wind F along x (no integral action): the
    tilt that balances it, tan(theta) = F / (m g), is commanded by q* = sin(theta / 2) = lambda2
    sigma(K2 / lambda2 zeta2), zeta2 = lambda1 sigma(K1 / lambda1 zeta1) at rest, zeta1 the camera's x over its
    height (sigma = tanh; the camera 0.08 m below the centre of mass, tilted with the body)."""
    c, m, g = config.control, config.vehicle.mass_kg, config.vehicle.gravity_m_s2
    theta = math.atan(F / (m * g))
    zeta2 = c.lambda2 / c.K2 * math.atanh(math.sin(theta / 2) / c.lambda2)
    zeta1 = c.lambda1 / c.K1 * math.atanh(zeta2 / c.lambda1)
    return zeta1 * (config.hover.height - 0.08 * math.cos(theta)) - 0.08 * math.sin(theta)


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", [(seed, 0.0) for seed in range(5)] + [(0, 1e-9)])
def test_a_constant_wind_holds_the_hover_off_by_the_static_gain_of_the_saturations(seed, dx):
    """The shipped loop has no integral action on position: under hover-wind's constant 0.3 N (no gust) the mean x
    over 25-40 s exceeds the windless run's (same seed, same noise) by the offset the saturations' static gain
    gives, 0.834 m, within 1 % (measured over seeds 0-4: 0.17-0.55 % with the shipped position-aware measurement,
    0.11-0.25 % with lemma24); the loop does not converge."""
    sets = [*QUICK, "wind.gust=null", f"initial.p_W=[{8.0 + dx!r}, 6.0, 8.0]"]
    means = []
    for force in ("[0.3, 0, 0]", "[0, 0, 0]"):
        scenario = api.load_scenario("hover-wind", [*sets, f"wind.force_W={force}"], seed=seed)
        simulation = api.simulate(scenario)
        t, p = simulation.log.get("truth.p_W")
        means.append(p[t >= 25.0, 0].mean())
        if force != "[0, 0, 0]":
            assert not api.score(scenario, simulation)["converged"]
    offset = _static_offset(0.3, cast(VisionScenario, scenario.config))
    assert offset == pytest.approx(0.834, abs=1e-3)
    assert means[0] - means[1] == pytest.approx(offset, rel=0.01)
