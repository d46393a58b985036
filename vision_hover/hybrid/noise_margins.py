"""How far the measurement noise moves the commanded input towards a guard (Sec. 5.4).

The guards that a *command* can cross at one tick, with the state still on its planned
value, are those that depend on the input: in TL the down-slope slip (F_f - mu_L F_N > 0),
in TLs an early lift-off (F_perp > 0 before the maneuver's last interval), and at
lift-off the re-contact of gear A (m zetadd_A < 0, ``guards.separation``) under the law
that flies the first instants. For each planned node this module draws the scenario's
measurement noise, runs the mode's low-level law on the noisy measurement of the planned
state (the plant clips to [F_min, F_max]) and evaluates the guard on the command. The
figure of a guard is its worst node's distance from the guard in standard deviations,
d = -mean / std (a guard value below zero is the safe side), and the largest value drawn
(a law that saturates towards a guard, as the TLs contact floor does, has a truncated
distribution: there the largest draw is the figure); docs/chapter5.md sizes the planner's
margins and the laws' saturations from these figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vision_hover.hybrid.guards import F_perp, friction_required, separation
from vision_hover.hybrid.model import Mode, normal_force
from vision_hover.hybrid.params import Terrain, Vehicle
from vision_hover.hybrid.reference import Maneuver
from vision_hover.hybrid.simulator import Noise
from vision_hover.hybrid.states import native

Array = np.ndarray


@dataclass(frozen=True)
class GuardNoise:
    """Noise figure of one input-dependent guard over a maneuver's nodes [N]."""

    guard: str
    mode: str
    margin_N: float      # the planner's margin for this guard
    std_N: float         # largest std of the guard value over the nodes
    mean_shift_N: float  # largest mean shift of the guard value (noise through saturation)
    sigmas: float        # smallest distance -mean/std over the nodes
    worst_N: float       # largest guard value over all draws and nodes (> 0: crossed)

    def as_dict(self) -> dict[str, float | str]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _native(v: Vehicle, ter: Terrain, mode: Mode, x: Array, u: Array) -> Array:
    """The 8-slot native state of a planned node (state layout of reference.py)."""
    if mode is Mode.TL:
        y = np.array([0.0, 0.0, x[0], 0.0, 0.0, x[1], *u])
    elif mode is Mode.TLs:
        y = np.array([x[0], 0.0, x[1], x[2], 0.0, x[3], *u])
    else:
        y = np.concatenate([x, u])
    return native(v, ter, mode, y[:6], y[6:8]) if mode is Mode.FF else y


def _commands(law, v: Vehicle, mode: Mode, y: Array, ref: Maneuver, tau: float, noise: Noise,
              draws: int, rng: np.random.Generator) -> Array:
    sig = np.array([noise.position, noise.position, noise.angle, noise.velocity, noise.velocity, noise.rate])
    if mode.contact:
        sig[[1, 4]] = 0.0
    out = np.empty((draws, 2))
    for k in range(draws):
        ym = y.copy()
        ym[:6] += rng.standard_normal(6) * sig
        out[k] = np.clip(law(ym, 1.0, ref, tau).value, v.F_min, v.F_max)
    return out


def _figure(name: str, mode: Mode, margin: float, values: list[tuple[float, Array]]) -> GuardNoise:
    """values: per node, (guard value at the planned input, guard values at the commands)."""
    std = max(float(np.std(g)) for _, g in values)
    shift = max(float(np.mean(g) - g0) for g0, g in values)
    sigmas = min(float(-np.mean(g) / max(np.std(g), 1e-12)) for _, g in values)
    return GuardNoise(name, mode.value, margin, std, shift, sigmas, max(float(np.max(g)) for _, g in values))


def guard_noise(v: Vehicle, ter0: Terrain, mu_lo: float, laws: dict, maneuvers: dict[Mode, Maneuver],
                noise: Noise, margin_force: float, margin_contact: float, margin_liftoff: float,
                draws: int = 2000, seed: int = 0) -> list[GuardNoise]:
    """Noise figures of the take-off's input-dependent guards (see the module docstring)."""
    rng = np.random.default_rng(seed)
    out: list[GuardNoise] = []
    tl = maneuvers.get(Mode.TL)
    if tl is not None:
        vals = []
        for t, x, u in zip(tl.t, tl.x, tl.u, strict=True):
            F = _commands(laws[Mode.TL], v, Mode.TL, _native(v, ter0, Mode.TL, x, u), tl, t, noise, draws, rng)

            def slip_down(F1, F2, x=x):
                return friction_required(v, ter0, x[0], x[1], F1, F2) - mu_lo * normal_force(v, ter0, x[0], F1 + F2)

            vals.append((float(slip_down(*u)), slip_down(F[:, 0], F[:, 1])))
        out.append(_figure("TL slip down-slope (mu_L)", Mode.TL, margin_force, vals))
    tls = maneuvers.get(Mode.TLs)
    if tls is not None:
        vals, last = [], len(tls.t) - 2
        for k, (t, x, u) in enumerate(zip(tls.t, tls.x, tls.u, strict=True)):
            if k >= last:
                continue
            F = _commands(laws[Mode.TLs], v, Mode.TLs, _native(v, ter0, Mode.TLs, x, u), tls, t, noise, draws, rng)
            vals.append((float(F_perp(v, ter0, x[1], *u)), F_perp(v, ter0, x[1], F[:, 0], F[:, 1])))
        out.append(_figure("TLs early lift-off (F_perp)", Mode.TLs, margin_contact, vals))
    ff = maneuvers.get(Mode.FF)
    if tls is not None and ff is not None:
        # the instant after lift-off: the TLs law at its last node, then the FF law at its first
        th, thd = tls.x[-1, 1], tls.x[-1, 3]
        F = _commands(laws[Mode.TLs], v, Mode.TLs, _native(v, ter0, Mode.TLs, tls.x[-1], tls.u[-1]), tls,
                      tls.t_f, noise, draws, rng)
        vals = [(-float(separation(v, ter0, th, thd, *tls.u[-1])), -separation(v, ter0, th, thd, F[:, 0], F[:, 1]))]
        out.append(_figure("re-contact at lift-off, TLs law", Mode.TLs, margin_liftoff, vals))
        F = _commands(laws[Mode.FF], v, Mode.FF, _native(v, ter0, Mode.FF, ff.x[0], ff.u[0]), ff, 0.0, noise,
                      draws, rng)
        vals = [(-float(separation(v, ter0, th, thd, *ff.u[0])), -separation(v, ter0, th, thd, F[:, 0], F[:, 1]))]
        out.append(_figure("re-contact at lift-off, FF law", Mode.FF, margin_liftoff, vals))
    return out
