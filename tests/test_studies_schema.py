"""Study files, sampling, values, statistics and the row store, without Dask (fast)."""

from __future__ import annotations

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from scipy import stats

from vision_hover.errors import ScenarioError
from vision_hover.evaluation.stats import quantiles, wilson
from vision_hover.studies.engine import load_study
from vision_hover.studies.sampling import Plan, run_seed
from vision_hover.studies.schema import builtin_study_names, parse_study
from vision_hover.studies.table import FIXED_COLUMNS, RowStore, build_table
from vision_hover.studies.values import as_override, same_bits, yaml_text

BASE = {"scenario": "double-integrator", "samples": 4,
        "set": {"plant.engine": "numpy", "duration": 1.0, "metrics.steady_state_start_s": 0.5}}


def study(**extra):
    return parse_study({**BASE, **extra}, "t")


@pytest.mark.parametrize("raw, words", [
    ({"samplez": 3}, ["unknown study key 'samplez'", "samples"]),
    ({"samples": 0}, ["'samples'"]),
    ({"samples": 10**9}, ["'samples'"]),
    ({"timeout_s": -1}, ["'timeout_s'"]),
    ({"batch": 0}, ["'batch'", "greater than or equal to 1"]),
    ({"batch": 1000}, ["'batch'", "256"]),
    ({"batch": 2.5}, ["'batch'", "integer"]),
    ({"batch": True}, ["'batch'", "not true/false"]),
    ({"samples": False}, ["'samples'", "not true/false"]),
    ({"timeout_s": True}, ["'timeout_s'", "not true/false"]),
    ({"axes": {"duration": {"uniform": [2.0, 1.0]}}}, ["axes.duration", "low < high"]),
    ({"axes": {"duration": {"uniform": [1.0, float("nan")]}}}, ["axes.duration"]),
    ({"axes": {"duration": {"uniform": [0, 1], "normal": [0, 1]}}}, ["exactly one"]),
    ({"axes": {"duration": {"linspace": [0, 1, 10**7]}}}, ["num"]),
    ({"axes": {"duration": {"logspace": [0.0, 1.0, 3]}}}, ["positive"]),
    ({"axes": {"duration": {"range": [0.0, 1.0, -0.1]}}}, ["step"]),
    ({"axes": {"duration": {"normal": [1.0, 0.0]}}}, ["std > 0"]),
    ({"axes": {"seed": {"values": [1, 2]}}}, ["'seed' cannot be set"]),
    ({"axes": {"a..b": {"values": [1]}}}, ["not a dotted"]),
    ({"axes": {"x": {"so3": {"as": "euler"}}}}, ["axes.x.so3.as"]),
    ({"derived": ["nope"]}, ["unknown derived quantity 'nope'"]),
    ({"success": [{"metric": "m", "lt": 1, "gt": 0}]}, ["exactly one of lt"]),
    ({"axes": {"duration": {"values": [1.0]}}}, ["'duration' is both in set and in axes"]),
])
def test_bad_study_is_one_line_naming_the_key(raw, words):
    with pytest.raises(ScenarioError) as err:
        study(**raw)
    text = str(err.value)
    assert "\n" not in text and text.startswith("study 't'")
    for w in words:
        assert w in text


def test_bad_scenario_key_in_an_axis_is_refused_at_load(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**BASE, "axes": {"controller.nope": {"values": [1.0]}}}))
    with pytest.raises(ScenarioError) as err:
        load_study(str(path))
    assert "controller.nope" in str(err.value) and "run 0" in str(err.value)
    with pytest.raises(ScenarioError, match="unknown study 'no-such-study'"):
        load_study("no-such-study")
    with pytest.raises(ScenarioError, match="is an axis"):
        path.write_text(yaml.safe_dump({**BASE, "axes": {"controller.prop13.sigma_max": {"values": [1.0]}}}))
        load_study(str(path), overrides=["controller.prop13.sigma_max=2.0"])


@pytest.mark.parametrize("name", builtin_study_names())
def test_builtin_studies_validate(name):
    s = load_study(name)
    assert s.config.samples >= 1 and s.config.claim and s.config.success


def test_floats_round_trip_through_set_text_bit_for_bit():
    rng = np.random.default_rng(1)
    values = [1e-5, 1.0e16, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 1 / 3, 123456789.0]
    values += list(rng.normal(size=200) * 10.0 ** rng.integers(-30, 30, size=200))
    for v in values:
        override, back = as_override("k", float(v))
        assert same_bits(yaml.safe_load(override.partition("=")[2]), float(v)), override
        assert same_bits(back, float(v))
    override, back = as_override("k", [1e-7, -2.5, 3])
    assert override == "k=[1.0e-7, -2.5, 3]" and same_bits(back, [1e-7, -2.5, 3])
    assert yaml.safe_load(yaml_text("1e-05")) == "1e-05"  # a string stays a string


def test_run_seeds_are_spawned_children_and_runs_are_pure_functions_of_the_index():
    children = np.random.SeedSequence(7).spawn(5)
    for i, child in enumerate(children):
        assert run_seed(7, i) == int(child.generate_state(1, np.uint32)[0])
    s = study(seed=7, samples=30, axes={
        "controller.prop13.sigma_max": {"values": [1.0, 1.5, 2.0]},
        "initial.p_W": {"direction": {"magnitude": {"uniform": [0.5, 2.0]}, "center": [0, 0, 1]}},
        "initial.rpy_deg": {"so3": {"as": "rpy_deg"}}})
    forward = [Plan(s, "double-integrator").spec(i) for i in range(30)]
    backward = [Plan(s, "double-integrator").spec(i) for i in reversed(range(30))][::-1]
    assert forward == backward
    assert [sp.cell for sp in forward[:6]] == [0, 1, 2, 0, 1, 2]
    assert len({sp.seed for sp in forward}) == 30
    # adding an axis changes no other axis's draws
    s2 = study(seed=7, samples=30, axes={**s.model_dump(by_alias=True)["axes"], "vehicle.mass_kg": {"uniform": [1, 2]}})
    for a, b in zip(forward, (Plan(s2, "double-integrator").spec(i) for i in range(30)), strict=True):
        assert all(same_bits(a.params[k], b.params[k]) for k in a.params)


def test_random_axes_have_their_distributions():
    n = 1200
    s = study(seed=3, samples=n, axes={
        "initial.rpy_deg": {"so3": {"as": "rpy_deg"}},
        "initial.p_W": {"direction": {"magnitude": {"uniform_ball": 2.0}}},
        "vehicle.mass_kg": {"log_uniform": [0.1, 10.0]}})
    plan = Plan(s, "double-integrator")
    specs = [plan.spec(i) for i in range(n)]
    # Haar measure on SO(3): the rotation angle has CDF (t - sin t) / pi
    angles = np.radians([sp.params["initial.rpy_deg.angle_deg"] for sp in specs])
    assert stats.kstest(angles, lambda t: (t - np.sin(t)) / np.pi).pvalue > 1e-3
    # uniform in a ball of radius 2: |p| has CDF (r / 2)^3; directions have zero mean
    p = np.array([sp.params["initial.p_W"] for sp in specs])
    r = np.linalg.norm(p, axis=1)
    np.testing.assert_allclose(r, [sp.params["initial.p_W.magnitude"] for sp in specs], rtol=1e-12)
    assert stats.kstest(r, lambda x: np.clip(x / 2.0, 0, 1) ** 3).pvalue > 1e-3
    assert np.all(np.abs((p / r[:, None]).mean(axis=0)) < 4 / math.sqrt(3 * n))
    logm = np.log([sp.params["vehicle.mass_kg"] for sp in specs])
    assert stats.kstest(logm, stats.uniform(np.log(0.1), np.log(100.0)).cdf).pvalue > 1e-3


def test_grids_cover_their_cells():
    s = study(samples=12, axes={"vehicle.mass_kg": {"linspace": [1.0, 2.0, 3]},
                                "initial.p_W": {"components": [{"range": [0.0, 1.0, 0.5]}, 0.0, 3.0]},
                                "controller.prop13.rho_max": {"logspace": [0.1, 10.0, 2]}})
    plan = Plan(s, "double-integrator")
    assert [d.name for d in plan.dims] == ["vehicle.mass_kg", "initial.p_W.0", "controller.prop13.rho_max"]
    assert plan.dims[1].values == (0.0, 0.5, 1.0) and plan.n_cells == 18
    cells = {tuple(plan.cell_values(c).values()) for c in range(18)}
    assert len(cells) == 18
    spec = plan.spec(5)
    assert plan.cell_values(5) == {"vehicle.mass_kg": spec.params["vehicle.mass_kg"],
                                   "initial.p_W.0": spec.params["initial.p_W.0"],
                                   "controller.prop13.rho_max": spec.params["controller.prop13.rho_max"]}


def test_wilson_interval_and_quantiles():
    p, lo, hi = wilson(5, 10)
    assert p == 0.5 and lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    p, lo, hi = wilson(0, 10)
    assert (p, lo) == (0.0, 0.0) and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson(10, 10)[1] == pytest.approx(0.7225, abs=1e-4)
    assert wilson(0, 0) == (None, None, None)
    assert quantiles([None, float("nan")]) == [None] * 7
    assert quantiles([1.0, 2.0, 3.0])[3] == 2.0


def test_conditions():
    s = study(success=[{"metric": "a", "lt": 1.0}, {"metric": "b", "eq": 0}, {"metric": "c", "present": True},
                       {"metric": "d", "eq": False}])
    a, b, c, d = s.success
    assert a.holds(0.5) and not a.holds(1.0) and not a.holds(None) and not a.holds(float("nan"))
    assert b.holds(0) and b.holds(0.0) and not b.holds(False) and not b.holds(2)
    assert c.holds(0.0) and not c.holds(None) and not c.holds(float("nan"))  # NaN: never converged
    assert d.holds(False) and not d.holds(0) and not d.holds(True)


def test_row_store_survives_a_crash_between_write_and_consolidate(tmp_path):
    store = RowStore(tmp_path)
    rows = [{"run": i, "cell": 0, "replicate": i, "seed": i, "status": "ok", "wall_s": 0.1 * i, "command": "x",
             "metric.a": i, "metric.b": None if i == 1 else 0.5 * i, "param.v": [1.0, 2.0 * i]} for i in range(4)]
    for r in rows[:3]:
        store.write(r)
    store.consolidate()
    assert not (tmp_path / "rows").exists()
    store.write(rows[3])
    store.write(rows[2])  # the same run again (e.g. merged, then a crash before its file was removed)
    assert store.finished() == {0, 1, 2, 3}
    store.consolidate()
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.column("run").to_pylist() == [0, 1, 2, 3]
    assert [f.name for f in table.schema][: len(FIXED_COLUMNS)] == list(FIXED_COLUMNS)
    assert str(table.schema.field("metric.a").type) == "int64"
    assert table.column("metric.b").to_pylist() == [0.0, None, 1.0, 1.5]
    assert table.column("param.v").to_pylist()[3] == [1.0, 6.0]
    assert not list(tmp_path.glob(".*tmp"))


def test_column_types_follow_the_values():
    t = build_table([{"run": 0, "metric.x": 1, "metric.y": True, "metric.z": "a"},
                     {"run": 1, "metric.x": 2.5, "metric.y": None, "metric.z": None}])
    assert [str(t.schema.field(c).type) for c in ("metric.x", "metric.y", "metric.z")] == ["double", "bool", "string"]
