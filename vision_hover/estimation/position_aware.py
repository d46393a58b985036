"""A position-aware attitude measurement for the observer (6.3)-(6.8), and the position filter it needs
(docs/estimators.md, "A position-aware measurement").

Why. R_m of Section 6.2.1 ({}^I_C R = {}^I X_bar {}^C X_bar^dagger from Lemma 24's directions (6.5)) is the
rotation of one frame's four bearings alone. For a small pattern seen from afar, a tilt of the camera and a
sideways step of the vehicle move the four image points almost alike, so the pixel noise of one frame moves R_m's
tilt and the implied position together (the tilt-translation ambiguity): R_m's tilt error is the per-frame
position error over the height. Given the camera position p_C, the bearings fix the attitude far better:
the rotation that aligns the body-frame bearings b_i = {}^B_C R K^-1 [y_i; 1] / |.| with the directions
a_i = (X_i - p_C) / |X_i - p_C| (Wahba's problem, :func:`wahba_rotation`), R_WB = argmin sum |a_i - R b_i|^2.

Which position. A position computed from the bearings with the observer's own R_hat ((6.18): the
virtual-camera image, up to scale, fixed here by the known landmark positions,
:func:`~vision_hover.estimation.mekf.position_from_bearings`) makes the Wahba attitude equal R_hat in the
ambiguous direction: the measurement echoes the estimate, and nothing corrects a tilt error (or the gyro bias
about that axis) there. A constant-velocity prior does not break the echo either: it only smooths the position.
The translational dynamics do: (3.1)-(3.2) with the force (3.5), in W (z up, no disturbance b):
p'' = (T / m) R e_3 - g e_3. A tilt error dtheta predicts a lateral acceleration error g dtheta, so the
predicted position leaves the one the bearings imply, and the tilt becomes observable over a time of the order
of sqrt(z / g). The image-equivalent step of a tilt and the acceleration it causes point in opposite directions
(a camera tilted toward +y sees the pattern as if the vehicle had moved to +y, and the thrust pushes it toward
-y), so the cross-gain between attitude and position must come from their joint covariance (a fixed-gain
position filter fed R_hat's acceleration and R_hat's position pushes the tilt the wrong way: docs/estimators.md).
:class:`ThrustLandmarkMEKF` is therefore the landmark MEKF of :mod:`vision_hover.estimation.mekf` with the
constant-velocity model replaced by the thrust-driven model above (the commanded thrust T, known onboard), and
its position p_hat feeds :func:`attitude_from_position`, the measurement the observer reads. The price: what
the model leaves out (drag, wind, the b of (3.5)) enters the tilt as |b| / g, as it would with an
accelerometer, unless the filter estimates b (``disturbance_walk`` > 0): then a constant b is learnt, slowly.

The error state gains the external acceleration d (the b of (3.5), a random walk when estimated), and the
transition the blocks of the acceleration a = f R_hat exp(S(dtheta)) e_3 - g e_3 + d, f = T/m:
d a / d dtheta = -f R_hat S(e_3), so over a step h (a held over h)

    dp += h dv + (h^2 / 2) (-f R_hat S(e_3) dtheta + dd),   dv += h (-f R_hat S(e_3) dtheta + dd)

and the nominal position and velocity are integrated exactly for the held acceleration. The process noise of
the velocity (``accel_noise``) is now the density of what the model leaves out (drag, gusts, thrust error),
not of the whole acceleration.
"""

from __future__ import annotations

import numpy as np

from vision_hover.estimation.mekf import LandmarkMEKF, MEKFNoise, MEKFPrior

Array = np.ndarray

E3 = np.array([0.0, 0.0, 1.0])
S_E3 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
"""S(e_3)."""


def wahba_rotation(b: Array, a: Array, weights: Array | None = None) -> Array:
    """The rotation R minimizing sum_i w_i |a_i - R b_i|^2 (Wahba's problem, by SVD): b (N, 3) vectors in the
    rotated frame, a (N, 3) the same vectors in the reference frame, N >= 2 not all parallel."""
    b = np.asarray(b, dtype=float)
    a = np.asarray(a, dtype=float)
    w = np.ones(len(b)) if weights is None else np.asarray(weights, dtype=float)
    B = (a * w[:, None]).T @ b
    U, _, Vt = np.linalg.svd(B)
    d = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    return U @ np.diag([1.0, 1.0, d if d != 0 else 1.0]) @ Vt


def body_bearings(uv: Array, K: Array, R_BC: Array) -> Array:
    """Unit bearings (N, 3) in B of undistorted pixels uv (N, 2): {}^B_C R K^-1 [y_i; 1] / |.|."""
    rays = np.column_stack([np.asarray(uv, dtype=float), np.ones(len(uv))]) @ np.linalg.inv(K).T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    return rays @ np.asarray(R_BC, dtype=float).T


def attitude_from_position(uv: Array, K: Array, R_BC: Array, X_W: Array, p_W: Array, o_B: Array,
                           R_offset: Array) -> Array:
    """R_WB from the bearings of landmarks X_W (N, 3) seen from the vehicle at p_W [m]: Wahba's rotation of the
    body bearings onto the directions from the camera centre p_C = p_W + R_offset o_B to the landmarks
    (R_offset: an attitude estimate, used for the camera's small offset o_B only). Exact for noise-free pixels
    at the true position (with R_offset the true attitude)."""
    p_C = np.asarray(p_W, dtype=float) + np.asarray(R_offset, dtype=float) @ np.asarray(o_B, dtype=float)
    a = np.asarray(X_W, dtype=float) - p_C
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    return wahba_rotation(body_bearings(uv, K, R_BC), a)


class ThrustLandmarkMEKF(LandmarkMEKF):
    """:class:`~vision_hover.estimation.mekf.LandmarkMEKF` (same nominal attitude, bias, position and velocity,
    same pixel model and Jacobian, same first-frame position and reset) with the thrust-driven translational
    model p'' = f R e_3 - g e_3 + d of (3.1), (3.2), (3.5) instead of the constant-velocity one, and the
    external acceleration d [m/s^2, W] as three more error states. Call :meth:`set_specific_thrust` with
    f = T / m [m/s^2] (the thrust commanded over the coming interval) before each :meth:`update_gyro`; until
    then f = g (hover).

    d starts at ``disturbance_W`` (default 0). With ``disturbance_walk`` = 0 it is held there (known); with
    ``disturbance_walk`` > 0 [m/s^2/sqrt(s)] it is estimated as a random walk from a prior of
    ``disturbance_prior`` [m/s^2] per axis: a constant wind or a thrust offset is then learnt (slowly: a
    constant d and a constant tilt error look alike to the dynamics, and only the pattern's shape tells them
    apart) instead of tilting the estimate."""

    dim_x = 15

    def __init__(self, K: Array, X_W: Array, o_B: Array, noise: MEKFNoise | None = None,
                 R0_WB: Array | None = None, prior: MEKFPrior | None = None, gravity: float = 9.81,
                 disturbance_W: Array | None = None, disturbance_walk: float = 0.0,
                 disturbance_prior: float = 0.1) -> None:
        if not (gravity > 0 and disturbance_walk >= 0 and disturbance_prior >= 0):
            raise ValueError("gravity must be > 0 and the disturbance's walk and prior >= 0 "
                             f"(got {gravity}, {disturbance_walk}, {disturbance_prior})")
        self.gravity = float(gravity)
        self.disturbance_walk = float(disturbance_walk)
        self.disturbance_prior = float(disturbance_prior) if disturbance_walk > 0 else 0.0
        super().__init__(K, X_W, o_B, MEKFNoise() if noise is None else noise, R0_WB,
                         MEKFPrior() if prior is None else prior)
        self.specific_thrust = self.gravity
        self.d_hat = np.zeros(3) if disturbance_W is None else np.array(disturbance_W, dtype=float)

    def extra_prior_sigmas(self) -> Array:
        """The external acceleration's prior standard deviation (0: held)."""
        return np.full(3, self.disturbance_prior)

    def set_specific_thrust(self, f: float) -> None:
        """The specific thrust f = T / m [m/s^2] along +z_B over the next propagation."""
        self.specific_thrust = float(f)

    def acceleration(self) -> Array:
        """The modelled acceleration f R_hat e_3 - g e_3 + d_hat [m/s^2] in W."""
        return self.specific_thrust * self.R_hat[:, 2] - self.gravity * E3 + self.d_hat

    def transition(self, omega_bar: Array, h: float) -> tuple[Array, Array, Array]:
        """(Phi, Q, exp(S(omega_bar h))) of the constant-velocity filter, extended by the external acceleration
        (its random walk in Q) and by the blocks of the acceleration held over the step (module docstring)."""
        F12, Q12, E = super().transition(omega_bar, h)
        eye = np.eye(3)
        F, Q = np.eye(self.dim_x), np.zeros((self.dim_x, self.dim_x))
        F[:12, :12], Q[:12, :12] = F12, Q12
        dA = -self.specific_thrust * (self.R_hat @ S_E3)
        F[6:9, 0:3], F[9:12, 0:3] = 0.5 * h * h * dA, h * dA
        F[6:9, 12:15], F[9:12, 12:15] = 0.5 * h * h * eye, h * eye
        Q[12:15, 12:15] = self.disturbance_walk**2 * h * eye
        return F, Q, E

    def _propagate(self, t: float, omega: Array | None) -> None:
        if self._t is not None and omega is not None and t > self._t:
            h = t - self._t
            a = self.acceleration()
            self.ekf.F, self.ekf.Q, E = self.transition(omega - self.b_hat, h)
            self.ekf.predict()
            self.R_hat = self.R_hat @ E
            self.p_hat = self.p_hat + self.v_hat * h + 0.5 * h * h * a
            self.v_hat = self.v_hat + h * a
        self._t = t if self._t is None else max(self._t, t)

    def inject(self, dx: Array) -> None:
        """The external acceleration's error into d_hat, then :meth:`LandmarkMEKF.inject`."""
        self.d_hat = self.d_hat + dx[12:15]
        super().inject(dx)

