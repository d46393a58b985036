"""The one multi-rate runner: periodic blocks on the physics clock, the plant advanced between events.

Every closed loop of the package (the vision episode, every truth-fed kind) is a list of
:class:`Block` objects (sensors, estimators, controllers), each with its own rate, and a plant
that :func:`run_blocks` advances from one event step to the next with the command held.

**The scheduling rule** (one for every loop; docs/architecture.md, "One runner"). The physics
clock ticks at steps i = 0, 1, 2, ... (t = i dt). Event k = 0, 1, 2, ... of a clock of rate r
fires at the first physics step i with

    i dt r + 1e-9 >= k                                                    (:func:`due`)

and at most one event fires per step (a late event moves to the next step, :func:`event_steps`).
The 1e-9 is in units of events: it absorbs the rounding of i dt r where an event instant k / r
falls exactly on a step. Because every rate is known before the run, the event steps are
computed up front and the plant can be advanced over a whole hold interval in one call.

The vision loop used another rule until issue 13 (``RateSchedule``: a running sum of periods,
1e-9 s of slack, instants missed by a slower physics clock skipped rather than caught up). For
every rate at or below the physics rate the two fire at the same steps wherever an event instant
is more than 1e-9 s from a step (``tests/test_runner.py`` shows it for every rate pair of the
built-in scenarios and a grid of others); above the physics rate they would differ (catch-up vs
skip), and such a rate is refused with one line
(:meth:`vision_hover.episode.base.ScenarioBase.clock_rates`), so the rule never meets one.

**Blocks** fire in the order of the list at each step where they are due; a block whose rate is
None fires at every step (a step-by-step hook: a callback, a frame link with random latencies),
and with one in the list the plant is advanced one step at a time. ``final_events=True`` also
fires the blocks due at the last step (``n_steps``, the every-step ones too), after which the
plant does not move (the vision loop samples its sensors at t = duration).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

Array = np.ndarray

EVENT_EPS = 1e-9
"""Slack of :func:`due`, in events."""


def due(step: int, count: int, dt: float, rate_hz: float) -> bool:
    """Whether the ``count``-th event of a ``rate_hz`` clock falls at or before physics step ``step``."""
    return step * dt * rate_hz + EVENT_EPS >= count


def event_steps(n_steps: int, dt: float, rate_hz: float) -> list[int]:
    """The physics steps below ``n_steps`` at which a ``rate_hz`` clock fires: its ``k``-th event at the first
    step where it is due (:func:`due`), and at most one event per step (a late event moves to the next)."""
    k = np.arange(math.ceil(n_steps * dt * rate_hz + EVENT_EPS) + 2, dtype=float)
    s = np.maximum(0.0, np.ceil((k - EVENT_EPS) / (dt * rate_hz)))
    for _ in range(2):  # settle rounding: the first step s with s dt rate + eps >= k, exactly as due()
        s = np.where((s > 0) & ((s - 1) * dt * rate_hz + EVENT_EPS >= k), s - 1, s)
        s = np.where(s * dt * rate_hz + EVENT_EPS < k, s + 1, s)
    offsets = np.arange(len(s))
    steps = np.maximum.accumulate(s - offsets) + offsets  # e_k = max(s_k, e_(k-1) + 1)
    return [int(x) for x in steps if x < n_steps]


@dataclass
class Block:
    """One periodic block of a loop: ``fire(step)`` runs at each of its events (``rate_hz`` None:
    at every physics step, which makes the plant advance step by step)."""

    name: str
    rate_hz: float | None
    fire: Callable[[int], None]


def run_blocks(
    blocks: Sequence[Block],
    n_steps: int,
    dt: float,
    advance: Callable[[int, int], None],
    final_events: bool = False,
    on_advanced: Callable[[int], None] | None = None,
) -> None:
    """Run the loop for ``n_steps`` physics steps of ``dt`` seconds.

    At every step where some block is due, the due blocks fire in list order; then
    ``advance(i, j)`` moves the plant from step i to the next event step j with whatever command
    the blocks left (zero-order hold). ``final_events``: also fire the events due at step
    ``n_steps`` (the plant stops there). ``on_advanced(j)`` is told after each advance (progress
    bars). A rate above the physics rate is refused (ValueError): the scenario validation refuses
    it first, with the scenario key (module docstring)."""
    physics_hz = 1.0 / dt
    horizon = n_steps + 1 if final_events else n_steps
    schedule: list[tuple[Block, set[int] | None]] = []
    points: set[int] = {0, n_steps}
    every_step = False
    for block in blocks:
        if block.rate_hz is None:
            schedule.append((block, None))
            every_step = True
            continue
        if block.rate_hz > physics_hz * (1.0 + 1e-12):
            raise ValueError(f"block '{block.name}' runs at {block.rate_hz:g} Hz, above the physics rate "
                             f"{physics_hz:g} Hz: its events would not fall on distinct physics steps")
        steps = set(event_steps(horizon, dt, block.rate_hz))
        schedule.append((block, steps))
        points |= steps
    order = list(range(n_steps + 1)) if every_step else sorted(points)
    for i, j in zip(order, [*order[1:], None], strict=True):
        if i < n_steps or final_events:
            for block, due in schedule:
                if due is None or i in due:
                    block.fire(i)
        if j is None:
            break
        advance(i, j)
        if on_advanced is not None:
            on_advanced(j)
