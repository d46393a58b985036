"""Section 4.4.3's upside-down start, the details behind Fig. 4.9 (docs/chapter4.md, "The upside-down start"):
z33(0) from the printed initial state, and the position error's plateau over 20-30 s as b2_hat's slowly excited
vertical component.

The scenario has no noise, so a seed changes nothing (seeds 0-4 give bitwise the same run); the closed-loop
figures are checked from five starts instead: the printed one moved by 1e-9 m and by 1 mm to 20 cm, tilted by the
same order in radians (as tests/test_path_following.py). The closed loop is the continuous one (the setting of
Lemma 17): the plateau is there without any sampling."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.control.path_following import PathGains, TorquePathFollower
from vision_hover.control.path_following_timing import TimingLaw
from vision_hover.control.references import horizontal_lemniscate
from vision_hover.geometry.rotations import Rx, Rz, rotation_from_rpy_deg
from vision_hover.messages import MocapSample
from vision_hover.testing.chapter4_loop import B2, F, J, M, initial, integrate, law

GAINS = PathGains()
B_T = np.array([0.3, -0.2, 0.1])  # Sec. 4.4.1, thesis frame, m/s^2
P0_T = np.array([10.0, -5.0, -3.0])  # Sec. 4.4.3: at rest at p(0), r3(0) = (0, 0, -1)
PERTURBATIONS = [1e-9, 1e-3, 1e-2, 0.05, 0.2]


def sigma(s: np.ndarray) -> np.ndarray:
    return 2 * s / np.sqrt(1 + s * s)


def r3d_at_rest(p_T: np.ndarray, gamma_dot: float, jet: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """r3d = F_d / |F_d| of (4.5)-(4.6) for a vehicle at rest at p_T (thesis frame) written out in numpy: u* of
    Sec. 4.4.1, z2 = -gamma' p_d', gamma'' = -(k1 z_gamma + k3 z_gamma^3) of (4.23) with gamma_r' = 0 (|z1| > 1 m,
    far from the trigger), sigma(z0) = 0. ``jet``: p_d, p_d', p_d'' at gamma(0)."""
    z1, z2 = p_T - jet[0], -gamma_dot * jet[1]
    ds = 2 / (1 + z1 * z1) ** 1.5
    ustar = -GAINS.k2 * (z2 + sigma(z1)) - sigma(z1) - ds * z2
    gdd = -(gamma_dot + gamma_dot**3)
    Fd = -ustar + 9.81 * np.array([0.0, 0.0, 1.0]) - (gamma_dot**2 * jet[2] + gdd * jet[1])
    return Fd / np.linalg.norm(Fd)


def test_z33_at_the_start_follows_from_the_printed_state() -> None:
    """z3 = r3 - r3d (Sec. 4.3), so z33(0) = -1 - r3d_3(0) for r3(0) = -e3, and -2 needs r3d(0) = e3: a purely
    vertical F_d. From the printed start the horizontal errors (9.3 and 5.7 m) saturate sigma and F_d / m is
    about (9.3, -5.0, 2.05) m/s^2 (the vehicle is 4 m above the path and must descend), so z33(0) = -1.19: the
    law's value equals the formula written out here (p_d at gamma(0) = 0 derived by hand from the printed
    lemniscate: phi(0) = 0, phi'(0) = 1, phi''(0) = 0). No gamma(0) on the path and no gamma'(0) in
    [0, 1] brings it below -1.25; only a start below the path (p3(0) = +3, the opposite vertical reading) comes
    near -2 (-1.85)."""
    c = np.sqrt(0.5)
    jet0 = (np.array([c, c, 1.0]), np.array([c, -c, 0.0]), np.array([-3 * c, -3 * c, 0.0]))
    np.testing.assert_allclose(horizontal_lemniscate(1.0).derivatives(0.0, 2), np.array(jet0), atol=1e-12)
    r3d = r3d_at_rest(P0_T, 1.0, jet0)
    ctl = TorquePathFollower(horizontal_lemniscate(1.0), GAINS, TimingLaw(), M, J, 250.0)
    sample = MocapSample(0.0, F @ P0_T, rotation_from_rpy_deg(np.array([180.0, 0.0, 0.0])), np.zeros(3), np.zeros(3))
    out = ctl.evaluate(sample, np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 0.0)
    assert float(out["psi_timing"]) == 0.0  # far from the trigger: (4.23) as written out above
    np.testing.assert_allclose(out["z3"], np.array([0.0, 0.0, -1.0]) - r3d, atol=1e-12)
    assert -1.25 < out["z3"][2] < -1.15
    path = horizontal_lemniscate(1.0)
    worst = max(r3d_at_rest(P0_T, gd, tuple(path.derivatives(g0, 2)))[2]
                for g0 in np.linspace(0.0, 7.7, 78) for gd in np.linspace(0.0, 1.0, 11))
    assert -1.0 - worst > -1.25
    assert -1.0 - r3d_at_rest(P0_T * np.array([1.0, 1.0, -1.0]), 1.0, jet0)[2] < -1.8


def perturbed_start(eps: float) -> tuple[np.ndarray, np.ndarray]:
    """(p_W, R_WB) of the printed start moved by eps [m] and tilted by eps [rad] (tests/test_path_following.py)."""
    return F @ P0_T + eps * np.array([0.6, -0.48, 0.64]), Rx(np.pi) @ Rx(eps) @ Rz(-0.5 * eps)


@pytest.fixture(scope="module", params=PERTURBATIONS)
def plateau(request: pytest.FixtureRequest) -> dict:
    """The continuous closed loop from the (perturbed) upside-down start to 30 s (max step 2 ms over the first
    10 s, where the loop is stiff), and the same from its state at 20 s with b2_hat replaced by b."""
    ctl = TorquePathFollower(horizontal_lemniscate(1.0), GAINS, TimingLaw(), M, J, 250.0)
    X0 = initial(ctl, *perturbed_start(request.param))
    _, Xa = integrate(ctl, B_T, X0, 0.0, 10.0, 2, max_step=2e-3)
    t, X = integrate(ctl, B_T, Xa[-1], 10.0, 30.0, 401)
    x20 = X[np.searchsorted(t, 20.0)].copy()
    x20[B2] = B_T
    t_b, X_b = integrate(ctl, B_T, x20, 20.0, 30.0, 201)
    return {"ctl": ctl, "t": t, "X": X, "t_b": t_b, "X_b": X_b}


def rms_error(ctl: TorquePathFollower, t: np.ndarray, X: np.ndarray, t0: float, t1: float) -> float:
    e = [np.linalg.norm(law(ctl, x)["z1"]) for x in X[(t >= t0) & (t <= t1)]]
    return float(np.sqrt(np.mean(np.square(e))))


def dz4_dz2(ctl: TorquePathFollower, X: np.ndarray) -> np.ndarray:
    """M = dz4/dz2 (2 x 3, thesis frame) by central differences of z4 in the velocity (z2 = pdot - gamma' p_d')."""
    cols = []
    for k in range(3):
        e = np.zeros(len(X))
        e[3 + k] = 1e-6
        cols.append((law(ctl, X + e)["z4"][:2] - law(ctl, X - e)["z4"][:2]) / 2e-6)
    return np.array(cols).T @ F


@pytest.mark.closed_loop
def test_the_plateau_is_b2_hat_slowly_excited_vertical_component(plateau: dict) -> None:
    """The 20-30 s plateau of Fig. 4.9's position error, in the continuous loop (so not the 250 Hz hold):

    * it is there: the error over 25-30 s is above 5 mm;
    * it is b2_hat's: the same loop with b2_hat := b at 20 s has less than a third of it (sigma(z0) or b1_hat
      := b alone change it by under 2 %: docs/chapter4.md);
    * b2_hat is wrong where the data excite it least. b2_tilde enters the loop only through
      h_tilde = (dz4/dz2) b2_tilde and is driven by b2_hat' = k_b2 (dz4/dz2)^T z4; with z4 ~ h_tilde / k4 on the
      slow time scale, b2_tilde' ~ -(k_b2 / k4) <M^T M> b2_tilde, M = dz4/dz2 averaged over 20-30 s. M kills the
      body-vertical (S(e3) R^T): <M^T M>'s smallest eigenvalue is below a tenth of the largest, its eigenvector
      within 10 deg of e3, and b2_tilde(20 s) lies along it (90 % of its square);
    * it decays as slowly as that eigenvalue says: from 20 to 30 s at a rate between 0.4 and 1 times
      (k_b2 / k4) lambda_min (the quasi-static estimate; the attitude loop takes part of h_tilde, so z4 and the
      adaptation are slower than it)."""
    ctl, t, X = plateau["ctl"], plateau["t"], plateau["X"]
    as_is = rms_error(ctl, t, X, 25.0, 30.0)
    assert as_is > 0.005
    assert rms_error(ctl, plateau["t_b"], plateau["X_b"], 25.0, 30.0) < as_is / 3
    window = (t >= 20.0) & (t <= 30.0)
    A = np.mean([dz4_dz2(ctl, x).T @ dz4_dz2(ctl, x) for x in X[window][::4]], axis=0)
    lam, vec = np.linalg.eigh(A)
    slow = vec[:, 0]
    assert lam[0] < 0.1 * lam[-1]
    assert abs(slow[2]) > np.cos(np.radians(10.0))
    b2_err = B_T - X[:, B2]
    i20, i30 = np.searchsorted(t, 20.0), np.searchsorted(t, 30.0)
    assert (b2_err[i20] @ slow) ** 2 > 0.9 * (b2_err[i20] @ b2_err[i20])
    rate = np.log(abs(b2_err[i20] @ slow) / abs(b2_err[i30] @ slow)) / (t[i30] - t[i20])
    predicted = GAINS.kb2 / GAINS.k4 * lam[0]
    assert 0.4 * predicted < rate < predicted
