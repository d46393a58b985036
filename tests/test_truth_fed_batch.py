"""Lockstep batches of truth-fed episodes (vision_hover/episode/truth_fed_batch.py): every episode of a batch
gives, bit for bit, the log and the metrics it gives alone; a diverging or failing run fails alone."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from vision_hover.control import compiled
from vision_hover.episode.base import DivergedError, check_finite
from vision_hover.episode.truth_fed import run_truth_fed
from vision_hover.episode.truth_fed_batch import batch_key, run_truth_fed_batch, simulate_batch
from vision_hover.messages import RigidBodyState
from vision_hover.runner import prepare_scenario
from vision_hover.studies.execute import execute_batch, execute_run, is_timing

KINDS = ("se3-landmark", "se3-landmark-noisy", "double-integrator")


def _overrides(k: int, rng: np.random.Generator, duration: float = 2.0) -> list[str]:
    p, r = rng.uniform(-3.0, 3.0, 3).tolist(), rng.uniform(-170.0, 170.0, 3).tolist()
    return ["plant.engine=numpy", f"duration={duration}", f"metrics.steady_state_start_s={duration / 2}",
            f"initial.p_W=[{p[0]!r}, {p[1]!r}, {p[2]!r}]", f"initial.rpy_deg=[{r[0]!r}, {r[1]!r}, {r[2]!r}]",
            f"initial.v_W=[{0.3 * k}, 0.0, -0.2]"]


def _configs(scenario: str, n: int, seed: int = 3) -> list:
    rng = np.random.default_rng(seed)
    return [prepare_scenario(scenario, _overrides(k, rng), 100 + k).config for k in range(n)]


def _assert_same_log(a, b) -> None:
    assert a.names() == b.names()
    for name in a.names():
        (ta, va), (tb, vb) = a.get(name), b.get(name)
        assert ta.shape == tb.shape and va.shape == vb.shape, name
        assert np.array_equal(ta, tb) and np.array_equal(va, vb, equal_nan=True), name


def _untimed(metrics: dict) -> str:
    """The metrics that do not time the machine, as text (exact: repr round-trips a float; nan equals nan)."""
    return repr({k: v for k, v in metrics.items() if not is_timing(k)})


@pytest.mark.parametrize("scenario", KINDS)
def test_a_batch_of_eight_gives_each_episode_its_log_and_metrics_alone(scenario):
    configs = _configs(scenario, 8)
    assert len({batch_key(c) for c in configs}) == 1 and batch_key(configs[0]) is not None
    assert len({(c.initial.p_W, c.seed) for c in configs}) == 8  # different poses and noise seeds
    from vision_hover.kinds import get_kind

    kind = get_kind(configs[0].kind)
    alone = [kind.simulate(c) for c in configs]
    together = simulate_batch(kind, configs)
    for c, a, b in zip(configs, alone, together, strict=True):
        _assert_same_log(a.log, b.log)
        assert _untimed(kind.score(c, a)) == _untimed(kind.score(c, b))


def test_a_diverging_episode_carries_its_nans_alone():
    configs = _configs("se3-landmark", 4)
    from vision_hover.kinds import get_kind

    kind = get_kind("se3-landmark")
    bad = configs[0].initial.state()
    bad = RigidBodyState(bad.p_W, np.array([np.inf, 0.0, 0.0]), bad.R_WB, bad.omega_B)
    initials = [None, bad, None, None]
    alone = [run_truth_fed(c, kind.controller(c), initial=s) for c, s in zip(configs, initials, strict=True)]
    together = run_truth_fed_batch(configs, [kind.controller(c) for c in configs], initials)
    for a, b in zip(alone, together, strict=True):
        _assert_same_log(a.log, b.log)
        assert np.array_equal(a.final_state.vector(), b.final_state.vector(), equal_nan=True)
    assert not np.isfinite(together[1].final_state.vector()).all()
    assert np.isfinite(together[0].final_state.vector()).all()
    with pytest.raises(DivergedError):
        check_finite(kind.finish(configs[1], together[1]))


@pytest.mark.parametrize("backend", ["auto", "vm"])
def test_the_mapped_law_is_the_law_per_row(backend, monkeypatch):
    """BatchCall (Function.map) of an agent's compiled law equals its FlatCall row by row, bit for bit, in
    generated C and in CasADi's virtual machine."""
    from vision_hover.kinds import get_kind

    monkeypatch.setenv("VISION_HOVER_CASADI", backend)
    rng = np.random.default_rng(4)
    for scenario in KINDS:
        config = _configs(scenario, 1)[0]
        law = get_kind(config.kind).controller(config).batch_law()
        single, batch = compiled.FlatCall(law.fn), compiled.BatchCall(law.fn, 16)
        shape = (16, law.inputs.size)
        inputs = law.inputs + np.where(rng.random(shape) < 0.5, rng.normal(0.0, 2.0, shape), 0.0)
        y = batch(inputs).copy()
        for k in range(16):
            single.x[...] = inputs[k]
            assert np.array_equal(single(), y[k]), (scenario, k)


def test_a_study_batch_gives_each_run_what_it_gives_alone_and_a_bad_run_fails_alone():
    rng = np.random.default_rng(8)
    requests: list[dict[str, Any]] = [
        {"scenario": "se3-landmark", "overrides": _overrides(k, rng), "seed": 7 + k, "keep_log": k == 0}
        for k in range(6)]
    requests[2] = {**requests[2], "overrides": [*requests[2]["overrides"], "controller.k_f=1.5"]}  # refused
    requests.append({"scenario": "double-integrator", "overrides": _overrides(0, rng), "seed": 1, "keep_log": False})
    outcomes = execute_batch(requests)
    assert len(outcomes) == len(requests)
    for k, (r, o) in enumerate(zip(requests, outcomes, strict=True)):
        if k == 2:
            assert o.output is None and "controller.k_f" in str(o.error)
            continue
        assert o.error is None and o.output is not None and o.wall_s > 0, o.traceback
        alone = execute_run(r["scenario"], r["overrides"], r["seed"], r["keep_log"])
        assert _untimed(o.output.metrics) == _untimed(alone.metrics)
        assert (o.output.log_npz is None) == (alone.log_npz is None)


def test_a_batch_whose_lockstep_raises_runs_each_alone(monkeypatch):
    import vision_hover.episode.truth_fed_batch as tfb

    def broken(kind, configs):
        raise RuntimeError("lockstep broke")

    monkeypatch.setattr(tfb, "simulate_batch", broken)
    rng = np.random.default_rng(2)
    requests: list[dict[str, Any]] = [
        {"scenario": "double-integrator", "overrides": _overrides(k, rng), "seed": k, "keep_log": False}
        for k in range(3)]
    for r, o in zip(requests, execute_batch(requests), strict=True):
        assert o.error is None and o.output is not None, o.traceback
        assert _untimed(o.output.metrics) == _untimed(execute_run(r["scenario"], r["overrides"], r["seed"]).metrics)
