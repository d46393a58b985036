"""Our model of the Sec. 3.5-3.6 Blade mQX experiment (scenario ``tracking-blade-mqx``) against the thesis's
figures (RMS 8.5 cm, max 16.8 cm, thrust well above zero), and the cause of its deviations: the 1.5 Hz response
lag makes the printed gains' loop unstable, and the projection bound of (3.17) is what holds the oscillation
(docs/chapter3.md, "The Blade mQX experiment"). Closed-loop figures over five seeds (the VICON noise differs)
and a 1e-9 perturbation of the initial state (docs/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover import api

RUNS = [(seed, 0.0) for seed in range(5)] + [(0, 1e-9)]
THESIS_RMS_M, THESIS_MAX_M = 0.085, 0.168


def _fly(seed: int, dx: float, sets: list[str]) -> tuple[dict, api.Simulation]:
    prepared = api.load_scenario("tracking-blade-mqx", [f"initial.p_W=[{dx!r}, 0.0, 0.0]", *sets], seed=seed)
    simulation = api.simulate(prepared)
    return api.score(prepared, simulation), simulation


def _law_rates(e: float, ed: float, a: float, bh: float, kb1: float, s1: float, r2: float,
               k3: float) -> tuple[float, float]:
    """(3.19)'s linearised rates for one channel at hover: (b_hat', the commanded rate of the acceleration state
    a). With s1 = sigma'(0), r2 = rho'(0): z2 = e' + s1 e, u* = -r2 z2 - s1 e - s1 (z2 - s1 e) (3.8),
    z3 = a + b_hat - u* (3.14), b_hat' = kb1 (z2 + (r2 + s1) z3) (3.17) inside the ball, and (3.19) makes
    a' = -k3 z3 - z2 - b_hat' + u*', with u*' evaluated on the model (a + b_hat for e'')."""
    z2 = ed + s1 * e
    ustar = -r2 * z2 - s1 * e - s1 * (z2 - s1 * e)
    z3 = a + bh - ustar
    bhd = kb1 * (z2 + (r2 + s1) * z3)
    return bhd, -k3 * z3 - z2 - bhd + (s1 * s1 - s1) * ed + (-r2 - s1) * (a + bh + s1 * ed)


def vertical_loop(kb1: float, lag_pole_hz: float | None, sigma_slope: float = 4.5, rho_slope: float = 2.0,
                  k3: float = 4.0) -> np.ndarray:
    """The system matrix of (3.19)'s vertical channel linearised at hover (R = I, constant reference and b,
    continuous time), with the thrust the vehicle produces lagging the controller's thrust state by a first-order
    pole. State (e, e', a_c, a_a, b_hat): position error, its rate, the acceleration the controller's thrust state
    commands, the one the vehicle produces, the estimate (:func:`_law_rates` with a = a_c); the vehicle:
    e'' = a_a, a_a' = 2 pi f (a_c - a_a). Without the lag, a_a is dropped and e'' = a_c."""
    M = np.zeros((5, 5))
    for j in range(5):
        e, ed, ac, aa, bh = np.eye(5)[j]
        bhd, acd = _law_rates(e, ed, ac, bh, kb1, sigma_slope, rho_slope, k3)
        if lag_pole_hz is None:
            M[:, j] = [ed, ac, acd, 0.0, bhd]
        else:
            M[:, j] = [ed, aa, acd, 2.0 * np.pi * lag_pole_hz * (ac - aa), bhd]
    if lag_pole_hz is None:
        M = np.delete(np.delete(M, 3, 0), 3, 1)
    return M


def tilt_loop(kb1: float, lag_pole_hz: float, sigma_slope: float = 4.5, rho_slope: float = 2.0,
              k3: float = 4.0) -> np.ndarray:
    """The same for one horizontal axis with the body rate lagging the rate command: the acceleration a = g theta
    is measured (the attitude comes from the mocap), its rate q = g omega follows g omega_cmd through the pole,
    and (3.19) picks omega_cmd so that the model's a' = g omega_cmd is :func:`_law_rates`'s commanded rate.
    State (e, e', a, q, b_hat)."""
    M = np.zeros((5, 5))
    for j in range(5):
        e, ed, a, q, bh = np.eye(5)[j]
        bhd, command = _law_rates(e, ed, a, bh, kb1, sigma_slope, rho_slope, k3)
        M[:, j] = [ed, a, q, 2.0 * np.pi * lag_pole_hz * (command - q), bhd]
    return M


def _growth(M: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvals(M).real))


def test_the_lag_makes_the_printed_loop_unstable_in_its_linearisation():
    """Without the lag the vertical loop at the printed gains is stable (slowest decay 2 /s); with the 1.5 Hz pole
    a pair near 1 Hz grows at 0.75 /s. It takes kb1 below about 0.45, or a pole above about 2.7 Hz, to make it
    stable; reading sigma's slope as the text's r = 3 instead of the printed formula's M r = 4.5 does not."""
    assert _growth(vertical_loop(1.0, None)) < -1.9
    M = vertical_loop(1.0, 1.5)
    ev = np.linalg.eigvals(M)
    worst = ev[np.argmax(ev.real)]
    assert worst.real > 0.7 and 0.8 < abs(worst.imag) / (2 * np.pi) < 1.1
    assert _growth(vertical_loop(0.4, 1.5)) < 0 < _growth(vertical_loop(0.5, 1.5))
    assert _growth(vertical_loop(1.0, 2.8)) < 0 < _growth(vertical_loop(1.0, 2.5))
    assert _growth(vertical_loop(1.0, 1.5, sigma_slope=3.0)) > 0


def test_the_rate_lag_makes_the_tilt_loop_unstable_near_the_oscillation_seen():
    """The horizontal axes with the 1.5 Hz rate lag: a pair at about 1.6 Hz (the scenario's x-y oscillation is at
    1.65-1.7 Hz) grows at 2.6 /s at kb1 = 1; stable without the estimator, for kb1 below about 0.42, or with a
    pole of 3 Hz."""
    ev = np.linalg.eigvals(tilt_loop(1.0, 1.5))
    worst = ev[np.argmax(ev.real)]
    assert worst.real > 2.0 and 1.4 < abs(worst.imag) / (2 * np.pi) < 1.8
    assert _growth(tilt_loop(0.4, 1.5)) < 0 < _growth(tilt_loop(0.45, 1.5))
    assert _growth(tilt_loop(1.0, 3.0)) < 0
    ev = np.linalg.eigvals(tilt_loop(0.0, 1.5))
    assert np.max(ev[np.abs(ev) > 1e-9].real) < -2.0  # kb1 = 0: the estimator's mode is the zero one


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", RUNS)
def test_the_model_of_the_experiment_meets_the_thesis_figures(seed, dx):
    """Steady state (10-30 s) RMS and max error within 25 % of the experiment's 8.5 / 16.8 cm; the thrust state
    stays well above zero (above half of hover, so far above T_min of Assumption 14); never at the link's range
    ends (the thrust command stays inside [0, 1.37 N])."""
    m, _ = _fly(seed, dx, [])
    assert abs(m["position_error_rms_m"] - THESIS_RMS_M) <= 0.25 * THESIS_RMS_M
    assert abs(m["position_error_max_m"] - THESIS_MAX_M) <= 0.25 * THESIS_MAX_M
    assert m["min_thrust_n"] > 0.5 * 0.080 * 9.81 and not m["assumption_14_violated"]
    assert m["command_link"]["thrust_clipped_fraction"] == 0.0


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", RUNS)
def test_the_projection_bound_holds_the_lag_driven_oscillation(seed, dx):
    """The cause of the deviations (b_hat1 at its bound, rate commands at their range ends, no convergence
    below 10 cm): the oscillation the lag makes the loop grow is limited only by the projection bound B + eps of
    (3.17). Doubling B doubles the error; without the lags the same link and noise give under 2 cm."""
    sets = ["duration=20"]
    m1, sim1 = _fly(seed, dx, sets)
    m2, _ = _fly(seed, dx, [*sets, "controller.B=2"])
    m0, _ = _fly(seed, dx, [*sets, "command_link.thrust_pole_hz=null", "command_link.rate_pole_hz=null"])
    t, b1 = sim1.log.get("ctrl.b1_hat")
    steady = t >= 10.0
    assert np.mean(np.linalg.norm(b1[steady], axis=1) > 0.9 * m1["projection_bound"]) > 0.8
    assert m2["position_error_rms_m"] > 1.6 * m1["position_error_rms_m"]
    assert m0["position_error_rms_m"] < 0.02 and m0["max_b1_hat_norm"] < 1.0
    assert m0["command_link"]["rate_clipped_fraction"] < 0.01 < m1["command_link"]["rate_clipped_fraction"]
