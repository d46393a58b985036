"""N truth-fed episodes in lockstep: one law call (``Function.map``) and one plant call per event for all of them.

A study of truth-fed runs spends its time in Python around each event of each episode (a mocap sample, a
controller update, a hold interval of the plant: some 25 µs per event, 9,600 events per 40 s episode of
``se3-landmark``). :func:`run_truth_fed_batch` flies N episodes of the same schedule together on the one
runner (:func:`vision_hover.systems.runner.run_blocks`, the same blocks in the same order at the same
steps as :func:`~vision_hover.episode.truth_fed.run_truth_fed`), each event once for all N:

- **mocap**: :class:`~vision_hover.world.mocap.MocapRows`, the noise-free sensor on (N, 18) rows (the
  arithmetic of :class:`~vision_hover.world.mocap.MocapSensor`, elementwise);
- **controller**: the agent's own compiled function over the N inputs
  (:class:`~vision_hover.control.compiled.BatchCall`, ``Function.map`` of the function its single
  update calls), the inputs as the agent fills them (:class:`~vision_hover.control.compiled.AgentLaw`);
  an agent that draws noise per update has its draws taken from its own generator up front, in the
  order and sizes it takes them alone (``rng.normal(0, s, (m, k))`` is m draws of size k in a row);
- **plant**: :func:`~vision_hover.world.numpy_plant.advance_many`, the numpy plant's compiled step loop for
  each of the N plants in one call.

Each episode's log is assembled by :func:`~vision_hover.episode.truth_fed.assemble`, as alone: the log and the
final state of every episode are bit for bit those of the episode run alone (tests/test_truth_fed_batch.py).
An episode that diverges carries its NaNs alone (nothing is shared between the rows); the caller's
divergence check fails it as alone. What joins a batch (:func:`batch_key`): the numpy plant without a command
link or gust, noise-free mocap (:attr:`~vision_hover.world.mocap.MocapSensor.noise_free`), a controller with a
compiled :meth:`batch_law`; and within one batch, one schedule (physics step, duration, mocap and controller
rates, truth decimation) and one law function. :func:`simulate_batch` sorts a kind's episodes into such
groups and flies the rest alone.

Timing: each episode's ``wall_time_s`` is the batch loop's wall time over N (its share).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from vision_hover.control import compiled
from vision_hover.episode.base import Simulation
from vision_hover.episode.truth_fed import Commands, Controller, TruthFedResult, assemble, make_plant, run_truth_fed
from vision_hover.messages import RigidBodyState
from vision_hover.scenarios.truth_fed import TruthFedScenario
from vision_hover.systems.runner import Block, event_steps, run_blocks
from vision_hover.world.mocap import MocapRows
from vision_hover.world.numpy_plant import LOG_COLUMNS, NumpyPlant, TruthLog, advance_many

Array = np.ndarray
SAMPLE_COLUMNS = {"p_W": slice(0, 3), "v_W": slice(3, 6), "R_WB": slice(6, 15), "omega_B": slice(15, 18)}
"""Where each field of :data:`~vision_hover.control.compiled.SAMPLE_FIELDS` lies in a mocap row."""


class NotBatchableError(ValueError):
    """An episode that cannot join a lockstep batch (the reason in the message)."""


def schedule_key(config: TruthFedScenario) -> tuple[Any, ...]:
    """What the episodes of one batch share: physics rate, duration, mocap and controller rates, truth decimation."""
    controller = getattr(config, "controller", None)
    return (config.plant.physics_hz, config.duration, config.mocap.rate_hz, getattr(controller, "rate_hz", None),
            config.log.truth_every)


def batch_key(config: TruthFedScenario) -> tuple[Any, ...] | None:
    """The group a scenario's episode can fly in (its :func:`schedule_key`), or None where it flies alone: not the
    numpy plant, mocap noise or a rate gyro, a command link or a gust."""
    if config.plant.engine != "numpy" or any(getattr(config, k, None) is not None for k in ("command_link", "gust")):
        return None
    m = config.mocap
    if m.position_sigma_m != 0 or m.attitude_sigma_rad != 0 or m.angular_velocity != "truth":
        return None
    return schedule_key(config)


_CALLS: dict[tuple[int, int], compiled.BatchCall] = {}


def _batch_call(fn: Any, n: int) -> compiled.BatchCall:
    """A :class:`~vision_hover.control.compiled.BatchCall` of ``fn`` over ``n`` inputs, kept per process."""
    key = (id(fn), n)
    if key not in _CALLS:
        _CALLS[key] = compiled.BatchCall(fn, n)
    return _CALLS[key]


def run_truth_fed_batch(configs: Sequence[TruthFedScenario], controllers: Sequence[Controller],
                        initials: Sequence[RigidBodyState | None] | None = None) -> list[TruthFedResult]:
    """Fly ``controllers[k]`` on the plant of ``configs[k]`` for every k at once (module docstring); the results
    of :func:`~vision_hover.episode.truth_fed.run_truth_fed` for each. Raises :class:`NotBatchableError` where the
    episodes cannot share a batch."""
    n = len(configs)
    if n == 0:
        return []
    keys = {batch_key(c) for c in configs}
    if None in keys or len(keys) != 1:
        raise NotBatchableError("the episodes do not share one schedule on the noise-free numpy setting")
    laws = [getattr(c, "batch_law", lambda: None)() for c in controllers]
    if (any(law is None for law in laws) or len({id(law.fn) for law in laws if law is not None}) != 1
            or len({c.rate_hz for c in controllers}) != 1):
        raise NotBatchableError("the controllers do not share one compiled law")
    agent_laws: list[compiled.AgentLaw] = [law for law in laws if law is not None]
    c0, law0 = configs[0], agent_laws[0]
    dt = 1.0 / c0.plant.physics_hz
    n_steps = round(c0.duration / dt)
    every = c0.log.truth_every
    truth = np.empty((n, -(-n_steps // every), LOG_COLUMNS))
    plants = [make_plant(c, None if initials is None else initials[k], TruthLog(truth[k], every))
              for k, c in enumerate(configs)]
    if any(type(p) is not NumpyPlant for p in plants):
        raise NotBatchableError("a plant is not the bare numpy plant")
    numpy_plants: list[NumpyPlant] = [p for p in plants if isinstance(p, NumpyPlant)]
    X = np.array([p.x for p in numpy_plants])
    surroundings = np.array([p.surroundings.values for p in numpy_plants])
    lag = np.array([p.surroundings.lag_state for p in numpy_plants])
    body = np.array([p._body for p in numpy_plants])
    mocap = MocapRows(c0.mocap)
    n_samples = len(event_steps(n_steps, dt, c0.mocap.rate_hz))
    n_updates = len(event_steps(n_steps, dt, controllers[0].rate_hz))
    meas = np.empty((n_samples, n, 19))
    out = np.empty((n_updates, n, law0.fn.nnz_out(0)))
    t_updates = np.empty(n_updates)
    call = _batch_call(law0.fn, n)
    call.x[...] = [law.inputs for law in agent_laws]
    slots = [(law0.sample[name], SAMPLE_COLUMNS[name]) for name in compiled.SAMPLE_FIELDS]
    noise = None
    if law0.noise is not None and any(law.noise_sigma > 0 for law in agent_laws):
        width = law0.noise.stop - law0.noise.start
        noise = np.zeros((n_updates, n, width))
        for k, law in enumerate(agent_laws):
            if law.noise_sigma > 0:
                assert law.rng is not None
                noise[:, k] = law.rng.normal(0.0, law.noise_sigma, (n_updates, width))
    f_slot, n_slot = law0.command
    f_B, n_B = np.zeros((n, 3)), np.zeros((n, 3))
    count = {"samples": 0, "updates": 0}
    wall0 = time.perf_counter()

    def sample_mocap(i: int) -> None:
        rows = meas[count["samples"]]
        rows[:, 0] = t = i * dt
        mocap.sample_rows(t, X, rows[:, 1:])
        count["samples"] += 1

    def update_controller(i: int) -> None:
        u = count["updates"]
        sample = meas[count["samples"] - 1, :, 1:]
        for slot, cols in slots:
            call.x[:, slot] = sample[:, cols]
        if noise is not None:
            call.x[:, law0.noise] = noise[u]
        y = call()
        out[u] = y
        f_B[...] = y[:, f_slot]
        n_B[...] = y[:, n_slot]
        t_updates[u] = i * dt
        count["updates"] += 1

    def advance(i: int, j: int) -> None:
        advance_many(X, i, j, dt, f_B, n_B, n_B, False, surroundings, lag, body, truth, every)

    run_blocks([Block("mocap", c0.mocap.rate_hz, sample_mocap),
                Block("controller", controllers[0].rate_hz, update_controller)], n_steps, dt, advance)
    share = (time.perf_counter() - wall0) / n
    rows = law0.rows
    results = []
    for k in range(n):
        y = out[:, k]
        signals = {name: y[:, rows.index[name]].reshape((n_updates, *rows.shapes[name])) for name in rows.names}
        log = assemble(truth[k], meas[:, k], Commands(t_updates, y[:, f_slot], y[:, n_slot]),
                       [(t_updates, signals)] if n_updates else [], tuple(getattr(controllers[k], "signals", ())))
        results.append(TruthFedResult(log, RigidBodyState.from_vector(X[k]), n_steps * dt, share, n_updates))
    return results


def simulate_batch(kind: Any, configs: Sequence[TruthFedScenario]) -> list[Simulation]:
    """``kind.simulate(config)`` for each of ``configs``, the episodes that can share a batch flown in lockstep
    (grouped by :func:`batch_key` and law, in order of first appearance), the others alone. ``kind``: a truth-fed
    kind with ``controller(config)`` and ``finish(config, result)`` (its ``simulate`` is the two around
    :func:`~vision_hover.episode.truth_fed.run_truth_fed`). Raises what an episode raises."""
    controllers = [kind.controller(c) for c in configs]
    groups: dict[tuple[Any, ...], list[int]] = {}
    for k, (config, controller) in enumerate(zip(configs, controllers, strict=True)):
        law = getattr(controller, "batch_law", lambda: None)()
        key = batch_key(config)
        groups.setdefault(("alone", k) if key is None or law is None else (key, id(law.fn)), []).append(k)
    results: list[TruthFedResult | None] = [None] * len(configs)
    for members in groups.values():
        if len(members) == 1:
            k = members[0]
            results[k] = run_truth_fed(configs[k], controllers[k])
            continue
        for k, res in zip(members, run_truth_fed_batch([configs[k] for k in members],
                                                       [controllers[k] for k in members]), strict=True):
            results[k] = res
    return [kind.finish(c, r) for c, r in zip(configs, results, strict=True)]


def batchable(kind: Any) -> bool:
    """Whether ``kind`` can fly its episodes in lockstep batches (:func:`simulate_batch`)."""
    return callable(getattr(kind, "controller", None)) and callable(getattr(kind, "finish", None))

