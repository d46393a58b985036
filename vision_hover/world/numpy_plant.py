"""The numpy plant of the truth-fed loop: the rigid body behind its actuators, in its surroundings.

Per physics step of length dt, at t = i dt, with the command (f_B, n_B [, omega_cmd_B]) held:

1. the first-order actuator lag (pole f_c, exact for a held input: y <- a y + (1 - a) u,
   a = exp(-2 pi f_c dt)) on the channels its mask selects; the others pass through;
2. quadratic drag of Section 2.7 from the state at the start of the step, held over it:
   F = -c_v ||v|| v (world), n = -c_w ||w|| w (body);
3. a constant world force, switched on for t >= ``start_s``;
4. one step of the rigid body (:func:`vision_hover.world.rigid_body.step_kernel`, on scalars: no array is
   allocated per step).

:func:`advance` runs steps i0..i1-1 in one compiled call and writes one row of
:data:`LOG_COLUMNS` (t, state, applied f_B and n_B before drag, world force) every ``log_every``
steps (:func:`advance_many`: the same for N plants in one call, the batch of a study);
:class:`Surroundings` holds the lag state and the numbers of 1-3 as one flat vector.
:func:`wrench` (the same steps 1-3 alone) serves plants stepped from Python (PyBullet).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from vision_hover.messages import RigidBodyState
from vision_hover.world.rigid_body import STATE_SIZE, RigidBodyParams, step_kernel

if TYPE_CHECKING:
    from vision_hover.world.pybullet_plant import PyBulletPlant

Array = np.ndarray
LOG_COLUMNS = 1 + STATE_SIZE + 9  # t, state (18), f_B, n_B, f_W
# surroundings vector: lag a, lag on (0/1), mask (6), c_v, c_w, force_W (3), start_s
_SURROUNDINGS_SIZE = 14


@dataclass
class Surroundings:
    """Actuator lag (with its state), drag and the switched constant force, as the kernels read them."""

    values: Array  # (14,): a, lag on, mask (6), c_v, c_w, force_W (3), start_s
    lag_state: Array  # (6,): the lag output y for (f_B, n_B)

    @staticmethod
    def make(dt: float, lag_pole_hz: float | None, lag_mask: Array, drag_linear: float, drag_angular: float,
             force_W: Array, start_s: float) -> Surroundings:
        """``lag_pole_hz`` None: no lag; ``lag_mask`` (6,) 1 where the lag acts on (f_B, n_B)."""
        a = 0.0 if lag_pole_hz is None else float(np.exp(-2.0 * np.pi * lag_pole_hz * dt))
        values = np.concatenate([[a, 0.0 if lag_pole_hz is None else 1.0], np.asarray(lag_mask, dtype=float),
                                 [drag_linear, drag_angular], np.asarray(force_W, dtype=float), [start_s]])
        return Surroundings(values, np.zeros(6))

    def set_constant_force(self, force_W: Array, start_s: float) -> None:
        """Replace the switched constant world force and its switch-on time (a wrapper that shapes the force in
        time sets it before each step: :class:`vision_hover.world.gust.GustPlant`)."""
        self.values[10:13] = force_W
        self.values[13] = start_s


@numba.njit(cache=True)
def wrench(x: Array, raw: Array, t: float, surroundings: Array, lag_state: Array, out: Array) -> None:
    """Steps 1-3 for the state ``x`` (18,) and the held command ``raw`` = (f_B, n_B) at time t: ``out`` (12,) =
    applied f_B, applied n_B (after the lag, before drag), world force (drag + switched force), drag torque.
    Advances ``lag_state``."""
    a, lag_on = surroundings[0], surroundings[1] != 0.0
    for j in range(6):
        if lag_on:
            lag_state[j] = a * lag_state[j] + (1.0 - a) * raw[j]
        else:
            lag_state[j] = raw[j]
        out[j] = lag_state[j] if surroundings[2 + j] != 0.0 else raw[j]
    c_v, c_w = surroundings[8], surroundings[9]
    speed = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
    spin = math.sqrt(x[15] * x[15] + x[16] * x[16] + x[17] * x[17])
    on = t >= surroundings[13]
    for j in range(3):
        out[6 + j] = -c_v * speed * x[3 + j] + (surroundings[10 + j] if on else 0.0)
        out[9 + j] = -c_w * spin * x[15 + j]


@numba.njit(cache=True)
def advance(x: Array, i0: int, i1: int, dt: float, f_B: Array, n_B_cmd: Array, omega_cmd: Array,
            rate_actuated: bool, surroundings: Array, lag_state: Array, body: Array, log: Array,
            log_every: int) -> None:
    """Physics steps i0..i1-1 (t = i dt) of the plant from ``x`` (in place) with the held command
    (f_B, n_B) [and ``omega_cmd``]; row i // log_every of ``log`` for each i % log_every == 0."""
    raw = np.empty(6)
    for j in range(3):
        raw[j], raw[3 + j] = f_B[j], n_B_cmd[j]
    w = np.empty(12)
    n_B = np.empty(3)
    for i in range(i0, i1):
        t = i * dt
        wrench(x, raw, t, surroundings, lag_state, w)
        if i % log_every == 0:
            row = log[i // log_every]
            row[0] = t
            row[1 : 1 + STATE_SIZE] = x
            row[1 + STATE_SIZE :] = w[0:9]
        for j in range(3):
            n_B[j] = w[3 + j] + w[9 + j]
        step_kernel(x, w[0:3], n_B, w[6:9], omega_cmd, rate_actuated, dt, body, x)


@numba.njit(cache=True)
def advance_many(X: Array, i0: int, i1: int, dt: float, F_B: Array, N_B: Array, Omega: Array, rate_actuated: bool,
                 surroundings: Array, lag_state: Array, body: Array, logs: Array, log_every: int) -> None:
    """:func:`advance` for N plants in one call, one after the other: row k of X (N, 18), of the (N, 3) commands,
    of ``surroundings`` (N, 14), ``lag_state`` (N, 6), ``body`` (N, 20), and ``logs[k]`` (N, rows, columns). Each
    plant runs the same kernel on its own rows, so it takes the steps it takes alone, bit for bit
    (tests/test_truth_fed_batch.py)."""
    for k in range(X.shape[0]):
        advance(X[k], i0, i1, dt, F_B[k], N_B[k], Omega[k], rate_actuated, surroundings[k], lag_state[k], body[k],
                logs[k], log_every)


def warm_up() -> None:
    """Load (or, the first time ever, compile) the kernels outside any timed part: one call each on scratch data."""
    x = RigidBodyState.at_rest((0.0, 0.0, 0.0)).vector()
    body = RigidBodyParams(1.0).vector()
    surroundings = Surroundings.make(1e-3, None, np.zeros(6), 0.0, 0.0, np.zeros(3), 0.0)
    advance(x, 0, 1, 1e-3, np.zeros(3), np.zeros(3), np.zeros(3), False, surroundings.values, surroundings.lag_state,
            body, np.empty((1, LOG_COLUMNS)), 1)
    wrench(x, np.zeros(6), 0.0, surroundings.values, surroundings.lag_state, np.empty(12))


def _float_vector(v: Array) -> Array:
    """``v`` as the float64 (3,) array the kernels take (no copy when it is one)."""
    if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (3,) and v.flags.c_contiguous:
        return v
    return np.ascontiguousarray(v, dtype=np.float64).reshape(3)


class TruthLog:
    """Where a truth-fed plant writes its truth: row i // ``every`` of ``rows`` (:data:`LOG_COLUMNS`: t, state,
    applied f_B and n_B before drag, world force) at every physics step i with i % every == 0."""

    def __init__(self, rows: Array, every: int) -> None:
        self.rows, self.every = rows, int(every)

    @staticmethod
    def none() -> TruthLog:
        """A log that keeps nothing (one scratch row, written at step 0 only)."""
        return TruthLog(np.empty((1, LOG_COLUMNS)), 2**62)


class NumpyPlant:
    """The numpy rigid body at a fixed step ``dt`` in its surroundings (module docstring), advanced over hold
    intervals in one compiled call; serves :class:`vision_hover.world.plant.Plant`."""

    def __init__(self, params: RigidBodyParams, initial: RigidBodyState, physics_hz: float,
                 surroundings: Surroundings | None = None, truth: TruthLog | None = None) -> None:
        self.dt = 1.0 / physics_hz
        self.params = params
        self._body = params.vector()
        self.x = initial.vector()
        self.surroundings = surroundings or Surroundings.make(self.dt, None, np.zeros(6), 0.0, 0.0, np.zeros(3), 0.0)
        self.truth = truth or TruthLog.none()
        warm_up()

    def state(self) -> RigidBodyState:
        """The current state (a copy)."""
        return RigidBodyState.from_vector(self.x)

    def state_vector(self) -> Array:
        """The current flat state (18,: :meth:`RigidBodyState.vector`), a copy."""
        return self.x.copy()

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        """Steps i0..i1-1 with the held command (f_B, n_B) [and ``omega_cmd_B``]."""
        f, n = _float_vector(f_B), _float_vector(n_B)
        rate = omega_cmd_B is not None
        s, truth = self.surroundings, self.truth
        omega = _float_vector(omega_cmd_B) if omega_cmd_B is not None else n
        advance(self.x, i0, i1, self.dt, f, n, omega, rate, s.values, s.lag_state, self._body, truth.rows, truth.every)

    def close(self) -> None:
        """Nothing to release."""


class SteppedPlant:
    """A PyBullet plant stepped one physics step at a time from Python in the same surroundings as
    :class:`NumpyPlant` (:func:`wrench`: the same lag and drag code), writing the same truth rows;
    serves :class:`vision_hover.world.plant.Plant`."""

    def __init__(self, plant: PyBulletPlant, surroundings: Surroundings, truth: TruthLog | None = None) -> None:
        self.plant = plant
        self.dt = plant.dt
        self.surroundings = surroundings
        self.truth = truth or TruthLog.none()
        warm_up()

    def advance(self, i0: int, i1: int, f_B: Array, n_B: Array, omega_cmd_B: Array | None = None) -> None:
        raw = np.concatenate([np.asarray(f_B, dtype=float), np.asarray(n_B, dtype=float)])
        s, log, every = self.surroundings, self.truth.rows, self.truth.every
        w = np.empty(12)
        for i in range(i0, i1):
            t = i * self.dt
            x = self.plant.state().vector()
            wrench(x, raw, t, s.values, s.lag_state, w)
            if i % every == 0:
                log[i // every] = np.concatenate([[t], x, w[:9]])
            self.plant.step(w[0:3], w[3:6] + w[9:12], w[6:9], omega_cmd_B)

    def state(self) -> RigidBodyState:
        return self.plant.state()

    def state_vector(self) -> Array:
        """The current flat state (18,: :meth:`RigidBodyState.vector`)."""
        return self.plant.state().vector()

    def close(self) -> None:
        self.plant.close()
