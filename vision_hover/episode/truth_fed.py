"""The generic truth-fed episode loop: plant + mocap sensor + controller, each at its rate.

One loop serves every truth-fed controller (Chapters 2-4, Appendix A), as two blocks on the one
multi-rate runner (:mod:`vision_hover.systems.runner`: its scheduling rule, event steps computed
up front). Per physics step of length dt = 1 / ``plant.physics_hz`` (>= 240 Hz), at t = i dt:

1. if a mocap sample is due (rate ``mocap.rate_hz``), sample the true state (:mod:`vision_hover.world.mocap`);
2. if a controller update is due (rate ``controller.rate_hz``), call
   ``controller.update(latest_sample)``; the command is held (zero-order hold) until the next update;
3. pass the held command through the optional first-order actuator lag (unknown to the controller);
4. add the world forces the scenario asks for: a constant disturbance force switched on at
   ``disturbance.start_s`` and the quadratic drag of Section 2.7, F = -c_v ||v|| v, n = -c_w ||w|| w
   (in body frame at the identity: a left-invariant covector field; ||v_B|| = ||v_W||);
5. advance the plant by dt.

Steps 3-5 belong to the plant (:mod:`vision_hover.world.numpy_plant`): between two events (a mocap
sample, a controller update) the runner asks it to advance over the whole hold interval, which the
numpy plant does in one compiled call; PyBullet is stepped from Python with the same lag and drag
code. What the loop records is kept in arrays and lists and becomes the signal log at the end.

The **controller** is a :class:`~vision_hover.control.contract.TruthFedController`
(:mod:`vision_hover.control.contract`, one contract for every loop): ``rate_hz`` [Hz] and
``update(sample: MocapSample) -> Actuation`` (body force f_B [N], body torque n_B [N m], or body-rate
command omega_cmd_B [rad/s]); optionally ``log_signals()`` (a dict, or a :class:`~vision_hover.signal_log.SignalRow`
of the law's output) recorded after every update as
``ctrl.<name>`` and declared in ``signals`` (name ``ctrl.<name>``, shape, units, frame:
:mod:`vision_hover.episode.truth_fed_channels`); the log refuses an undeclared one. The loop keeps
the arrays it is given (no copy): return arrays the controller does not change afterwards.

A controller written in thesis frames converts at its own boundary with
:mod:`vision_hover.geometry.frames`; the loop knows only simulator frames
(W: z up, gravity -z; B: x forward, y left, z up).

Logged signals (:class:`~vision_hover.signal_log.SignalLog`):
``truth.p_W, truth.v_W, truth.R_WB, truth.omega_B`` and the applied actuation
``truth.f_B, truth.n_B`` (after the lag, before drag) and world force ``truth.f_W`` (disturbance + drag)
every ``log_every`` physics steps; ``meas.p_W, meas.v_W, meas.R_WB, meas.omega_B`` per mocap sample;
``cmd.f_B, cmd.n_B`` (and ``cmd.omega_B`` when rate actuated) and ``ctrl.*`` per controller update.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from vision_hover.control.contract import TruthFedController
from vision_hover.episode.truth_fed_channels import EVAL_CHANNELS, LOOP_CHANNELS
from vision_hover.messages import Actuation, MocapSample, RigidBodyState
from vision_hover.randomness import rng_for
from vision_hover.scenarios.command_link import with_link_and_gust
from vision_hover.scenarios.truth_fed import DragConfig, TruthFedScenario
from vision_hover.signal_log import Channel, SignalLog, SignalRow, stack_rows
from vision_hover.systems.runner import Block, event_steps, run_blocks
from vision_hover.world.command_link import CommandLink, LinkCounts
from vision_hover.world.mocap import MocapSensor
from vision_hover.world.numpy_plant import LOG_COLUMNS, NumpyPlant, SteppedPlant, Surroundings, TruthLog
from vision_hover.world.plant import Plant

if TYPE_CHECKING:
    pass

Array = np.ndarray
Vec3 = tuple[float, float, float]


Controller = TruthFedController
"""What the truth-fed loop drives (:mod:`vision_hover.control.contract`, module docstring)."""


# --------------------------------------------------------------------------- plants


def make_plant(config: TruthFedScenario, initial: RigidBodyState | None = None,
               truth: TruthLog | None = None) -> Plant:
    """The plant ``config.plant.engine`` names for ``config.vehicle`` in the scenario's surroundings
    (:func:`make_surroundings`), starting at ``initial`` (default: ``config.initial``), writing its truth
    into ``truth``; in the gust and behind the command link where the scenario has those sections
    (:func:`vision_hover.scenarios.command_link.with_link_and_gust`)."""
    state = config.initial.state() if initial is None else initial
    params, physics_hz = config.vehicle.params(), config.plant.physics_hz
    surroundings = make_surroundings(config, 1.0 / physics_hz)
    plant: Plant
    if config.plant.engine == "numpy":
        plant = NumpyPlant(params, state, physics_hz, surroundings, truth)
    else:
        from vision_hover.world.pybullet_plant import PyBulletPlant

        plant = SteppedPlant(PyBulletPlant(params, state, physics_hz=physics_hz), surroundings, truth)
    return with_link_and_gust(plant, surroundings, config)  # sections command_link and gust, where present


def make_surroundings(config: TruthFedScenario, dt: float) -> Surroundings:
    """The actuator lag, drag and disturbance sections as the plants read them."""
    a, d = config.actuators, config.disturbance
    return Surroundings.make(dt, a.lag_pole_hz, a.mask(), config.drag.linear, config.drag.angular,
                             np.asarray(d.force_W, dtype=float), d.start_s)


# --------------------------------------------------------------------------- the loop


@dataclass
class TruthFedResult:
    """What :func:`run_truth_fed` returns."""

    log: SignalLog
    final_state: RigidBodyState
    sim_time_s: float
    wall_time_s: float
    n_controller_updates: int
    link_counts: LinkCounts | None = None
    """What the command link counted (section ``command_link``; None without one)."""

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall time (> 1: faster than real time)."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def drag_wrench(drag: DragConfig, state: RigidBodyState) -> tuple[Array, Array]:
    """Quadratic drag of Section 2.7: world force [N] and body torque [N m]."""
    v, w = np.asarray(state.v_W), np.asarray(state.omega_B)
    return -drag.linear * np.linalg.norm(v) * v, -drag.angular * np.linalg.norm(w) * w


@dataclass
class Commands:
    """The commands of a run as arrays: update times (m,), f_B and n_B (m, 3), and the body-rate commands of the
    rate-actuated updates (their times and values; None when there are none)."""

    t: Array
    f_B: Array
    n_B: Array
    omega_B: tuple[Array, Array] | None = None

    @staticmethod
    def of(commands: list[tuple[float, Actuation]]) -> Commands:
        """From the loop's list of (t, held command)."""
        tc = np.array([c[0] for c in commands])
        f = np.array([c[1].f_B for c in commands], dtype=float).reshape(-1, 3)
        n = np.array([c[1].n_B for c in commands], dtype=float).reshape(-1, 3)
        rated = [(tk, c.omega_cmd_B) for tk, c in commands if c.omega_cmd_B is not None]
        omega = (np.array([r[0] for r in rated]), np.array([r[1] for r in rated], dtype=float)) if rated else None
        return Commands(tc, f, n, omega)


def signal_runs(signals: list[tuple[float, Mapping[str, Array]]]) -> list[tuple[Array, dict[str, Array]]]:
    """The controller's logged signals as (times, name -> stacked values) per run of updates with the same
    signals (rows of one :class:`SignalRow` layout stacked and sliced; dicts transposed)."""
    out: list[tuple[Array, dict[str, Array]]] = []
    start = 0
    while start < len(signals):
        stop = _run_end(signals, start)
        run = signals[start:stop]
        ts = np.array([tk for tk, _ in run])
        first = run[0][1]
        if isinstance(first, SignalRow):
            out.append((ts, stack_rows([row for _, row in run if isinstance(row, SignalRow)])))
        else:
            out.append((ts, {name: np.array(column, dtype=float) for name, column in
                             zip(first, zip(*(values.values() for _, values in run), strict=True), strict=True)}))
        start = stop
    return out


def assemble(truth: Array, meas: Array, commands: Commands, signals: list[tuple[Array, dict[str, Array]]],
             declared: tuple[Channel, ...]) -> SignalLog:
    """The signal log of a run from what the loop collected (module docstring): the truth rows, the mocap
    samples as rows (t, p_W, v_W, R_WB row-major, omega_B), the commands and the controller's signals
    (:func:`signal_runs`); ``declared``: the controller's ``ctrl.*`` channels. The single loop and the
    lockstep batch (:mod:`.truth_fed_batch`) both end here."""
    log = SignalLog((*LOOP_CHANNELS, *declared, *EVAL_CHANNELS))
    t = truth[:, 0]
    for name, cols in (("p_W", slice(1, 4)), ("v_W", slice(4, 7)), ("R_WB", slice(7, 16)), ("omega_B", slice(16, 19)),
                       ("f_B", slice(19, 22)), ("n_B", slice(22, 25)), ("f_W", slice(25, 28))):
        values = truth[:, cols]
        log.extend(f"truth.{name}", t, values.reshape(-1, 3, 3) if name == "R_WB" else values)
    if len(meas):
        ts = meas[:, 0]
        for name, cols in (("p_W", slice(1, 4)), ("v_W", slice(4, 7)), ("R_WB", slice(7, 16)),
                           ("omega_B", slice(16, 19))):
            values = meas[:, cols]
            log.extend(f"meas.{name}", ts, values.reshape(-1, 3, 3) if name == "R_WB" else values)
    if len(commands.t):
        log.extend("cmd.f_B", commands.t, commands.f_B)
        log.extend("cmd.n_B", commands.t, commands.n_B)
        if commands.omega_B is not None:
            log.extend("cmd.omega_B", *commands.omega_B)
    for ts, named in signals:
        for name, v in named.items():
            log.extend(f"ctrl.{name}", ts, v)
    return log


def _run_end(signals: list[tuple[float, Mapping[str, Array]]], start: int) -> int:
    """The end of the run of updates from ``start`` whose signals have the same names in the same order
    (rows of one :class:`SignalRow` layout, or dicts with the same keys)."""
    first, stop = signals[start][1], start + 1
    if isinstance(first, SignalRow):
        layout = first.layout
        while stop < len(signals) and isinstance(row := signals[stop][1], SignalRow) and row.layout is layout:
            stop += 1
        return stop
    keys = tuple(first)
    while stop < len(signals) and not isinstance(signals[stop][1], SignalRow) and tuple(signals[stop][1]) == keys:
        stop += 1
    return stop


_ZERO_COMMAND = Actuation(np.zeros(3), np.zeros(3))


@dataclass
class _Held:
    """What the truth-fed blocks share between events: the latest mocap sample, the held command
    (f_B, n_B [, omega_cmd_B]; zero before the first update), the numbers of samples and controller updates."""

    sample: MocapSample | None = None
    command: Actuation = _ZERO_COMMAND
    n_samples: int = 0
    n_updates: int = 0


def run_truth_fed(
    config: TruthFedScenario,
    controller: Controller,
    progress: bool = False,
    initial: RigidBodyState | None = None,
    on_step: Callable[[float, RigidBodyState], None] | None = None,
) -> TruthFedResult:
    """Run ``controller`` on the plant of ``config`` for ``config.duration`` seconds.

    ``initial`` overrides ``config.initial`` (tests sample initial states this way);
    ``on_step(t, truth)`` is called each physics step before the plant advances (optional hook; it makes
    the plant advance one step per call).
    """
    dt = 1.0 / config.plant.physics_hz
    n_steps = round(config.duration / dt)
    every = config.log.truth_every
    truth = np.empty((-(-n_steps // every), LOG_COLUMNS))
    plant = make_plant(config, initial, TruthLog(truth, every))
    assert plant.dt == dt
    mocap = MocapSensor(config.mocap, rng_for(config.seed, "mocap"))
    log_signals = getattr(controller, "log_signals", None)
    meas = np.empty((len(event_steps(n_steps, dt, config.mocap.rate_hz)), 19))  # one row per mocap sample
    state_vector = plant.state_vector if isinstance(plant, NumpyPlant | SteppedPlant) else (
        lambda: plant.state().vector())
    commands: list[tuple[float, Actuation]] = []
    signals: list[tuple[float, Mapping[str, Array]]] = []
    bar = tqdm(total=n_steps, disable=not progress, desc=config.kind or "truth-fed", unit="step", leave=False)
    wall0 = time.perf_counter()
    loop = _Held()

    def sample_mocap(i: int) -> None:
        row = meas[loop.n_samples]
        row[0] = t = i * dt
        loop.sample = mocap.sample_vector(t, state_vector(), row[1:])
        loop.n_samples += 1

    def update_controller(i: int) -> None:
        t = i * dt
        assert loop.sample is not None  # the first mocap sample is taken at step 0
        loop.command = cmd = controller.update(loop.sample)
        loop.n_updates += 1
        commands.append((t, cmd))
        if log_signals is not None:
            signals.append((t, log_signals()))

    def advance(i: int, j: int) -> None:
        cmd = loop.command
        plant.advance(i, j, cmd.f_B, cmd.n_B, cmd.omega_cmd_B)

    blocks = [Block("mocap", config.mocap.rate_hz, sample_mocap),
              Block("controller", controller.rate_hz, update_controller)]
    if on_step is not None:  # the hook makes the plant advance one step per call
        hook = on_step
        blocks.append(Block("on_step", None, lambda i: hook(i * dt, plant.state())))
    try:
        run_blocks(blocks, n_steps, dt, advance,
                   on_advanced=(lambda j: bar.update(j - bar.n)) if progress else None)
        state = plant.state()
        log = assemble(truth, meas[:loop.n_samples], Commands.of(commands), signal_runs(signals),
                       tuple(getattr(controller, "signals", ())))
    finally:
        bar.close()
        plant.close()
    wall = time.perf_counter() - wall0
    return TruthFedResult(log, state, n_steps * dt, wall, loop.n_updates,
                          plant.counts if isinstance(plant, CommandLink) else None)
