"""Studies on real Dask clusters: a 2-worker LocalCluster, and a scheduler + worker this test starts
on localhost; real worker processes killed with a signal; real Parquet files read back by pyarrow."""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from vision_hover.cli import main
from vision_hover.studies.engine import dask_client, load_study, run_study
from vision_hover.studies.execute import execute_run, flatten_metrics, is_timing
from vision_hover.studies.table import FIXED_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 5.0

# 10 runs: sigma_max ~ N(0.5, 1) is negative in some (a failed row: the scenario refuses it); run 5
# simulates 4000 s with the controller at the physics rate (a timed-out row: about a minute of work on the
# development machine, far past TIMEOUT_S on any machine; the compiled laws made the old 400 s at 100 Hz
# a few seconds); the rest simulate 1 s of the double integrator.
FAULTY: dict[str, Any] = {
    "description": "test study: ok, failed and timed-out runs",
    "claim": "none",
    "scenario": "double-integrator",
    "set": {"plant.engine": "numpy", "controller.rate_hz": 240.0, "metrics.steady_state_start_s": 0.5},
    "seed": 11,
    "samples": 10,
    "axes": {
        "duration": {"values": [1.0, 1.0, 1.0, 1.0, 1.0, 4000.0]},
        "controller.prop13.sigma_max": {"normal": [0.5, 1.0]},
        "initial.p_W": {"direction": {"magnitude": {"uniform": [0.5, 2.0]}, "center": [0.0, 0.0, 1.0]}},
    },
    "metrics": ["position_error_final_m", "max_abs_u"],
    "success": [{"metric": "bound_violations", "eq": 0}, {"metric": "position_error_final_m", "lt": 1.0}],
    "timeout_s": TIMEOUT_S,
    "keep_logs": 2,
}

# 6 runs of about a second each: se3-landmark from attitudes uniform on SO(3)
SE3: dict[str, Any] = {
    "scenario": "se3-landmark",
    "set": {"plant.engine": "numpy", "duration": 3.0, "metrics.steady_state_start_s": 1.5},
    "seed": 5,
    "samples": 6,
    "axes": {"initial.rpy_deg": {"so3": {"as": "rpy_deg"}}},
    "metrics": ["position_error_final_m"],
    "success": [{"metric": "bound_violations", "eq": 0}],
    "timeout_s": 120.0,
}


# 8 runs in two lockstep batches of 4 (batch: 4) of 1 s of the double integrator: sigma_max ~ N(0.5, 1) is refused
# in runs 1 and 5 (a failed row inside each batch); the timeout of a batch: test_a_batch_past_its_timeout_...
BATCHED = {**FAULTY, "seed": 6, "samples": 8, "batch": 4, "keep_logs": 1,
           "axes": {k: v for k, v in FAULTY["axes"].items() if k != "duration"},
           "set": {**FAULTY["set"], "duration": 1.0}}


def write_study(path: Path, raw: dict) -> str:
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return str(path)


def comparable(table: pa.Table) -> list[dict]:
    """The rows without the columns that time the machine."""
    keep = [c for c in table.column_names if c != "wall_s" and not (c.startswith("metric.") and is_timing(c))]
    return table.select(keep).to_pylist()


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        c.wait_for_workers(2)
        yield c


def _two_workers(client, tmp: Path, raw: dict):
    study = load_study(write_study(tmp / "study.yaml", raw))
    outcome = run_study(study, tmp / "out", client=client, progress=False)
    return study, outcome, tmp / "out"


@pytest.fixture(scope="module")
def faulty_two_workers(client, tmp_path_factory):
    return _two_workers(client, tmp_path_factory.mktemp("faulty2"), FAULTY)


@pytest.fixture(scope="module")
def batched_two_workers(client, tmp_path_factory):
    return _two_workers(client, tmp_path_factory.mktemp("batched2"), BATCHED)


def test_batched_runs_are_the_runs_alone_and_a_refused_run_fails_alone(batched_two_workers):
    from vision_hover.studies.engine import _tasks

    study, outcome, out = batched_two_workers
    def tasks(todo: list[int]) -> list[list[int]]:
        return [[spec.index for spec in task] for task in _tasks(study, study.plan, todo, {})]

    assert tasks(list(range(8))) == [[0, 1, 2, 3], [4, 5, 6, 7]]
    assert tasks([1, 2, 5, 6, 7]) == [[1, 2], [5, 6, 7]]  # --resume: by index alone
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["run"] for r in rows] == list(range(8)) and outcome.ran == 8
    assert [r["status"] for r in rows] == ["ok", "failed", "ok", "ok", "ok", "failed", "ok", "ok"]
    assert (out / "logs" / "run-00000000" / "log.npz").is_file()
    for r in rows:
        spec = study.plan.spec(r["run"])
        if r["status"] == "failed":
            assert "controller.prop13.sigma_max" in r["error"], r
            continue
        alone = execute_run(spec.scenario, spec.overrides, spec.seed).metrics
        compared = 0
        for key, value in r.items():
            if key.startswith("metric.") and not is_timing(key) and value is not None:
                assert alone[key.removeprefix("metric.")] == value, key
                compared += 1
        assert compared >= 8


def test_a_batch_past_its_timeout_runs_again_alone_and_only_the_slow_run_times_out():
    from vision_hover.studies.worker import RunProcess

    base = ["plant.engine=numpy", "controller.rate_hz=240.0", "metrics.steady_state_start_s=0.5"]
    requests: list[dict[str, Any]] = [
        {"scenario": "double-integrator", "overrides": [*base, f"duration={d}"], "seed": k,
         "keep_log": False, "kind": "double-integrator"} for k, d in enumerate([1.0, 4000.0, 1.0])]
    proc = RunProcess()
    try:
        results = proc.run_batch(requests, 2.0)
    finally:
        proc.close()
    assert [r["status"] for r in results] == ["ok", "timed out", "ok"], results
    assert results[1]["wall_s"] >= 2.0
    for r, request in zip(results[::2], requests[::2], strict=True):
        alone = execute_run(request["scenario"], request["overrides"], request["seed"]).metrics
        assert repr({k: v for k, v in r["metrics"].items() if not is_timing(k)}) == repr(
            {k: v for k, v in alone.items() if not is_timing(k)})


def test_failing_and_timed_out_runs_are_rows(faulty_two_workers):
    _, outcome, out = faulty_two_workers
    table = pq.read_table(out / "results.parquet")
    rows = table.to_pylist()
    assert [r["run"] for r in rows] == list(range(10)) and outcome.ran == 10
    for r in rows:
        negative = r["param.controller.prop13.sigma_max"] <= 0
        long = r["param.duration"] == 4000.0
        if negative:  # refused by the scenario inside the run: a failed row naming the key
            assert r["status"] == "failed" and "controller.prop13.sigma_max" in r["error"], r
            assert (out / "logs" / f"run-{r['run']:08d}.txt").is_file()
        elif long:
            assert r["status"] == "timed out" and f"{TIMEOUT_S:g} s" in r["error"], r
            assert r["wall_s"] >= TIMEOUT_S
        else:
            assert r["status"] == "ok" and r["error"] is None and r["success"] is not None, r
            assert r["metric.position_error_final_m"] is not None
    statuses = {r["status"] for r in rows}
    assert statuses == {"ok", "failed", "timed out"}, "the study must exercise all three"
    assert outcome.counts == {s: sum(r["status"] == s for r in rows) for s in ("ok", "failed", "timed out")}
    assert (out / "logs" / "run-00000001").is_dir() and rows[1]["status"] == "ok"  # keep_logs: 2 (run 0 fails)
    assert len(list((out / "logs").iterdir())) == 1 + sum(r["status"] != "ok" for r in rows)


def test_same_table_on_one_worker_of_a_scheduler_the_test_starts(faulty_two_workers, batched_two_workers, tmp_path):
    _, _, out2 = faulty_two_workers
    dask = Path(sys.executable).with_name("dask")
    scheduler_file = tmp_path / "scheduler.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(scheduler_file)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nthreads", "1", "--nworkers", "1",
                                       "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(1, timeout=120)
        study_file = write_study(tmp_path / "faulty.yaml", FAULTY)
        code = main(["study", study_file, "--scheduler", address, "--out", str(tmp_path / "out1"), "--no-progress"])
        assert code == 0
        batched_file = write_study(tmp_path / "batched.yaml", BATCHED)
        code = main(["study", batched_file, "--scheduler", address, "--out", str(tmp_path / "out1b"), "--no-progress"])
        assert code == 0
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            p.wait(timeout=60)
    one = pq.read_table(tmp_path / "out1" / "results.parquet")
    two = pq.read_table(out2 / "results.parquet")
    assert one.schema.names == two.schema.names
    assert comparable(one) == comparable(two)
    one_b = pq.read_table(tmp_path / "out1b" / "results.parquet")
    two_b = pq.read_table(batched_two_workers[2] / "results.parquet")
    assert one_b.schema.names == two_b.schema.names and comparable(one_b) == comparable(two_b)
    report = (tmp_path / "out1" / "report.md").read_text()
    assert "95 % CI" in report and "vision-hover run double-integrator" in report
    assert (tmp_path / "out1" / "report-rate.png").is_file()


def test_killed_worker_loses_no_row_and_a_reproduce_line_repeats_its_run(client, tmp_path):
    """With batches of 2 (a killed worker's batch is given to another worker whole); runs of 200 s make tasks
    of about a second, so a worker is busy at the first row."""
    slow = {**SE3["set"], "duration": 200.0, "metrics.steady_state_start_s": 100.0}
    study = load_study(write_study(tmp_path / "se3.yaml", {**SE3, "set": slow, "samples": 6, "batch": 2}))
    killed: list[int] = []

    def kill_a_busy_worker(row: dict) -> None:
        if killed:
            return
        busy = [addr for addr, keys in client.processing().items() if keys]
        if not busy:
            return  # try at the next row
        pids = client.run(os.getpid, workers=busy[:1])
        pid = next(iter(pids.values()))
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    outcome = run_study(study, tmp_path / "out", client=client, progress=False, on_row=kill_a_busy_worker)
    assert killed, "a worker was killed mid-run"
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert [r["run"] for r in rows] == list(range(6)) and outcome.ran == 6
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    client.wait_for_workers(2, timeout=120)  # the nanny restarted it
    assert killed[0] not in client.run(os.getpid).values()

    # the worst row's command, run as a user would, gives its metrics bit for bit
    row = max(rows, key=lambda r: r["metric.position_error_final_m"])
    run_dir = tmp_path / "again"
    words = shlex.split(row["command"])
    assert words[:2] == ["vision-hover", "run"]
    subprocess.run([sys.executable, "-m", "vision_hover.cli", *words[1:], "--out", str(run_dir), "--no-progress"],
                   check=True, env=dict(os.environ, PYTHONPATH=str(ROOT)), stdout=subprocess.DEVNULL)

    again = flatten_metrics(json.loads((run_dir / "metrics.json").read_text()))
    compared = 0
    for key, value in row.items():
        name = key.removeprefix("metric.")
        if key.startswith("metric.") and not is_timing(key) and value is not None:
            assert again[name] == value and type(again[name]) is type(value), key
            compared += 1
    assert compared >= 8


@pytest.mark.parametrize("batch", [1, 3])
def test_interrupted_study_keeps_its_rows_and_resume_runs_only_the_missing(client, tmp_path, batch):
    raw = {**FAULTY, "axes": {k: v for k, v in FAULTY["axes"].items() if k != "duration"},
           "set": {**FAULTY["set"], "duration": 1.0}, "samples": 10, "batch": batch}
    study = load_study(write_study(tmp_path / "s.yaml", raw), samples=10)
    seen: list[int] = []

    def interrupt_after_three(row: dict) -> None:
        seen.append(row["run"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    out = tmp_path / "out"
    first = run_study(study, out, client=client, progress=False, on_row=interrupt_after_three)
    assert first.interrupted and first.ran == 3
    kept = {r["run"]: r for r in pq.read_table(out / "results.parquet").to_pylist()}
    assert set(kept) == set(seen)  # merged at once; the runs in flight were stopped, not written
    with pytest.raises(Exception, match="not empty"):
        run_study(study, out, client=client, progress=False)
    ran: list[int] = []
    second = run_study(study, out, client=client, progress=False, resume=True, on_row=lambda r: ran.append(r["run"]))
    assert sorted(ran) == sorted(set(range(10)) - set(kept)) and second.ran == len(ran)
    rows = {r["run"]: r for r in pq.read_table(out / "results.parquet").to_pylist()}
    assert sorted(rows) == list(range(10))
    for run, r in kept.items():
        assert rows[run]["wall_s"] == r["wall_s"]  # not run again
    other = load_study(write_study(tmp_path / "s.yaml", raw), samples=10, overrides=["vehicle.mass_kg=2.0"])
    with pytest.raises(Exception, match="holds another study"):
        run_study(other, out, client=client, progress=False, resume=True)


def test_parquet_schema_is_the_documented_one(faulty_two_workers):
    _, _, out = faulty_two_workers
    schema = pq.read_schema(out / "results.parquet")
    doc = (ROOT / "docs" / "studies.md").read_text(encoding="utf-8")
    section = doc.split("## The table", 1)[1].split("\n## ", 1)[0]
    documented = dict(re.findall(r"^\| `([a-z_]+)` \| `([a-z0-9]+)` \|", section, flags=re.M))
    assert list(documented) == list(FIXED_COLUMNS)
    for name, kind in documented.items():
        assert str(schema.field(name).type) == kind, name
    assert b"vision_hover.study" in schema.metadata
    for name in schema.names[len(FIXED_COLUMNS):]:
        assert name.split(".", 1)[0] in ("param", "derived", "metric"), name


def test_cli_lists_studies_and_refuses_bad_input_with_one_line(tmp_path, capsys):
    assert main(["studies"]) == 0
    listed = capsys.readouterr().out
    assert "ch2-almost-global" in listed and "ch6-observer-domain" in listed
    bad = write_study(tmp_path / "bad.yaml", {**SE3, "axes": {"initial.rpy_deg": {"so3": {"as": "x"}}}})
    assert main(["study", bad, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "axes.initial.rpy_deg.so3.as" in err
    assert main(["study-report", str(tmp_path)]) == 2
    assert "not a study folder" in capsys.readouterr().err


@pytest.mark.parametrize(("scenario", "overrides"), [
    ("double-integrator", ["plant.engine=numpy", "duration=2.0", "metrics.steady_state_start_s=1.0"]),
    ("hover", ["camera.profile=ci", "camera.renderer=analytic", "plant.engine=numpy", "duration=2.0"]),
])
def test_the_warm_up_leaves_nothing_in_the_run(scenario, overrides):
    """A run process flies the first WARM_UP_S of a kind's first run before that run's timeout starts
    (studies/child.py): the run that follows gives the metrics a run without the warm-up gives."""
    from vision_hover.studies.execute import warm_run

    before = execute_run(scenario, overrides, 3).metrics
    warm_run(scenario, overrides, 3)
    after = execute_run(scenario, overrides, 3).metrics
    def scalars(metrics):  # repr: NaN (no convergence time) equals itself
        return {k: repr(v) for k, v in metrics.items() if not is_timing(k)}
    assert scalars(after) == scalars(before)
