"""Run a study on Dask: an embedded LocalCluster or an existing scheduler; rows as runs finish.

- Cluster: ``LocalCluster`` with worker processes of one thread each (BLAS and numba threads pinned
  to 1, in the workers and in their run processes), as many as cores; or ``--scheduler ADDRESS``
  for a running Dask cluster whose workers have vision_hover installed. Nothing in a run depends
  on where it runs (:mod:`.sampling`).
- Submission: a window of runs in flight (four per worker thread); a finished run's row is written
  at once (:mod:`.table`), then the next run is submitted.
- Faults: a run that raises, or whose run process dies, is a failed row; one past ``timeout_s`` is
  a timed-out row (:mod:`.worker`); a worker that dies mid-run has its runs given to other workers
  by the scheduler (up to ``distributed.scheduler.allowed-failures`` deaths per run, then a failed
  row). Ctrl-C keeps every finished row; ``--resume`` runs only the missing ones.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import os
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from vision_hover import yaml_loader
from vision_hover.errors import ScenarioError
from vision_hover.studies.child import THREAD_VARIABLES, one_line
from vision_hover.studies.sampling import Plan, RunSpec, resolve_scenario, scenario_payload
from vision_hover.studies.schema import StudyConfig, load_study_file, parse_study
from vision_hover.studies.table import STUDY_METADATA_KEY, RowStore

STUDY_FILE = "study.yaml"
LOGS = "logs"
WINDOW_PER_THREAD = 4


@dataclass
class Study:
    """A validated study, ready to plan runs."""

    name: str
    config: StudyConfig
    scenario: str
    cli_overrides: list[str] = field(default_factory=list)

    @functools.cached_property
    def plan(self) -> Plan:
        return Plan(self.config, self.scenario, self.cli_overrides)

    def resolved(self) -> dict[str, Any]:
        """What ``DIR/study.yaml`` holds: everything that defines the runs."""
        return {"name": self.name, "scenario_resolved": self.scenario, "cli_set": list(self.cli_overrides),
                "study": self.config.model_dump(mode="json", by_alias=True)}


CHECK_TRIES = 16
"""Runs of a cell tried at load until one validates (a random draw may be refused: a failed row)."""


def _check_runs(study: Study) -> None:
    """Validate the first cell of each scenario (every axis key and type): refused with one line
    when none of its first :data:`CHECK_TRIES` runs validates."""
    from vision_hover.runner import prepare_scenario

    plan = study.plan
    axis_keys = set(study.config.axes)
    for o in study.cli_overrides:
        key = o.partition("=")[0].strip()
        if key in axis_keys:
            raise ScenarioError(f"study '{study.name}': --set {key}: that key is an axis of the study")
    for cell in _scenario_cells(plan):
        errors: list[ScenarioError] = []
        for index in range(cell, min(study.config.samples, cell + CHECK_TRIES * plan.n_cells), plan.n_cells):
            spec = plan.spec(index)
            try:
                prepare_scenario(spec.scenario, list(spec.overrides), spec.seed)
                errors = []
                break
            except ScenarioError as exc:
                errors.append(exc)
                if "unknown scenario" in str(exc):  # a bad key: no other draw helps
                    break
        if errors:
            raise ScenarioError(f"study '{study.name}', run {cell} ({plan.spec(cell).scenario}): {errors[0]}") from None
    names = {d.name for d in plan.dims}
    if study.config.report.heatmap:
        for dim in study.config.report.heatmap:
            if dim not in names:
                raise ScenarioError(f"study '{study.name}': report.heatmap '{dim}' is not a grid dimension; "
                                    f"grid dimensions: {', '.join(sorted(names)) or 'none'}")


def _scenario_cells(plan: Plan) -> range:
    """The first cell of each scenario of the plan (the scenario axis is the slowest dimension)."""
    stride = plan.n_cells // len(plan.scenario_values) if plan.scenario_values else plan.n_cells
    return range(0, plan.n_cells, stride)


def load_study(name_or_path: str, samples: int | None = None, overrides: Sequence[str] = ()) -> Study:
    """Load and validate a built-in study or a study file, with ``--samples`` and ``--set``."""
    name, path, raw, config = load_study_file(name_or_path)
    if samples is not None:
        config = parse_study({**raw, "samples": samples}, name)
    study = Study(name, config, resolve_scenario(config.scenario, path), list(overrides))
    _check_runs(study)
    return study


def load_study_dir(out_dir: Path) -> Study:
    """The study a study folder was run with (``DIR/study.yaml``)."""
    path = Path(out_dir) / STUDY_FILE
    if not path.is_file():
        raise ScenarioError(f"'{out_dir}' is not a study folder (no {STUDY_FILE})")
    try:
        data = yaml_loader.load(path.read_text(encoding="utf-8"))
        name, scenario, cli_set, raw = data["name"], data["scenario_resolved"], data["cli_set"], data["study"]
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise ScenarioError(f"'{path}' is not a study file written by vision-hover study ({exc})") from None
    return Study(name, parse_study(raw, name), scenario, list(cli_set))


RESUMABLE_KEYS = ("samples", "batch")
"""Study keys a ``--resume`` may change: how many runs, and how they are grouped (not what a run gives)."""


def _same_study(a: dict[str, Any], b: dict[str, Any]) -> bool:
    strip = [{**x, "study": {k: v for k, v in x["study"].items() if k not in RESUMABLE_KEYS}} for x in (a, b)]
    return strip[0] == strip[1]


def prepare_out_dir(study: Study, out_dir: Path, resume: bool) -> None:
    """Create the study folder and ``study.yaml``; on ``resume`` check the folder holds this study."""
    out_dir = Path(out_dir)
    path = out_dir / STUDY_FILE
    resolved = study.resolved()
    stored = yaml_loader.load(path.read_text(encoding="utf-8")) if path.is_file() else None
    only_study_file = out_dir.is_dir() and [p.name for p in out_dir.iterdir()] == [STUDY_FILE]
    if resume and stored is not None:
        if not _same_study(stored, resolved):
            raise ScenarioError(f"'{out_dir}' holds another study (or other --set values): {STUDY_FILE} differs; "
                                "--resume needs the same study, --set and scenario (only --samples may change)")
    elif only_study_file and stored == resolved:
        pass  # a start that ran nothing (no cluster came up): start again
    elif out_dir.exists() and any(out_dir.iterdir()):
        raise ScenarioError(f"study folder '{out_dir}' is not empty; --resume continues it, or choose another --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(yaml.safe_dump(resolved, sort_keys=False), encoding="utf-8")
    os.replace(tmp, path)


def derived_values(study: Study, spec: RunSpec) -> dict[str, Any]:
    """The study's derived quantities of one run (None where its scenario does not validate)."""
    if not study.config.derived:
        return {}
    from vision_hover.runner import prepare_scenario
    from vision_hover.studies.derived import DERIVED

    try:
        config = prepare_scenario(spec.scenario, list(spec.overrides), spec.seed).config
    except ScenarioError:
        return {f"derived.{n}": None for n in study.config.derived}
    return {f"derived.{n}": DERIVED[n](config) for n in study.config.derived}


def make_row(study: Study, spec: RunSpec, result: dict[str, Any]) -> dict[str, Any]:
    """The table row of one run from the worker's result."""
    metrics = result.get("metrics") or {}
    row: dict[str, Any] = {"run": spec.index, "cell": spec.cell, "replicate": spec.replicate, "seed": spec.seed,
                           "status": result["status"], "error": result.get("error"), "success": None,
                           "wall_s": result.get("wall_s"), "command": spec.command()}
    row.update({f"param.{k}": v for k, v in spec.params.items()})
    row.update(derived_values(study, spec))
    row.update({f"metric.{k}": v for k, v in metrics.items()})
    if result["status"] == "ok" and study.config.success:
        row["success"] = all(c.holds(metrics.get(c.metric)) for c in study.config.success)
    return row


def _keep_log(out_dir: Path, spec: RunSpec, result: dict[str, Any]) -> None:
    logs = out_dir / LOGS
    logs.mkdir(exist_ok=True)
    if result["status"] != "ok":
        text = (f"run {spec.index}: {result['status']}: {result.get('error')}\nreproduce: {spec.command()}\n\n"
                + (result.get("traceback") or ""))
        (logs / f"run-{spec.index:08d}.txt").write_text(text, encoding="utf-8")
    elif result.get("log_npz"):
        folder = logs / f"run-{spec.index:08d}"
        folder.mkdir(exist_ok=True)
        (folder / "log.npz").write_bytes(result["log_npz"])
        (folder / "command.txt").write_text(spec.command() + "\n", encoding="utf-8")


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A client of ``scheduler``, or of an embedded LocalCluster of ``workers`` processes (default:
    one per core), one thread each, BLAS threads pinned to 1."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ScenarioError(f"--scheduler {scheduler}: no Dask scheduler answers there ({one_line(exc)})") from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **{v: 1 for v in THREAD_VARIABLES}}
    # worker-saturation 1.0: a worker holds one run at a time, so none waits behind another's while a
    # worker is idle (Dask's default 1.1 rounds up to two runs per one-thread worker)
    settings = {"distributed.nanny.pre-spawn-environ": environ, "distributed.scheduler.worker-saturation": 1.0}
    with dask.config.set(settings), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                         scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},  # its HTTP routes: any free port
                         silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


@dataclass
class StudyOutcome:
    """What a study command did."""

    out_dir: Path
    total: int
    ran: int
    counts: dict[str, int]
    wall_s: float
    runs_wall_s: float = 0.0
    """From the first run submitted (cluster up, run processes started) to the last row."""
    interrupted: bool = False


def _warm_up(client: Any, kinds: list[str]) -> None:
    """Start every worker's run processes before the first run (a task pinned to each worker thread)."""
    from vision_hover.studies.worker import warm_up

    futures = []
    for addr, n in client.nthreads().items():
        for k in range(n):
            futures.append(client.submit(warm_up, kinds, key=f"vh-warm-{uuid.uuid4().hex}-{k}", workers=[addr],
                                         allow_other_workers=False, pure=False))
    errors = []
    for f in futures:
        try:
            f.result()
        except Exception as exc:  # a worker that cannot start runs fails its runs, one row each
            errors.append(exc)
    if futures and len(errors) == len(futures):
        raise ScenarioError(f"no Dask worker could start a run process (is vision_hover installed on the "
                            f"workers?): {one_line(errors[0])}")


def run_study(study: Study, out_dir: Path, *, workers: int | None = None, scheduler: str | None = None,
              resume: bool = False, progress: bool = True, client: Any = None,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> StudyOutcome:
    """Run the study's missing runs into ``out_dir``; returns counts. ``client``: an existing Dask
    client (tests), else one from :func:`dask_client`. ``on_row(row)`` is called after each row is
    written."""
    from tqdm import tqdm

    out_dir = Path(out_dir)
    prepare_out_dir(study, out_dir, resume)
    store = RowStore(out_dir)
    plan, cfg = study.plan, study.config
    done = store.finished() if resume else set()
    todo = [i for i in range(cfg.samples) if i not in done]
    payloads: dict[str, Any] = {}
    metadata = {STUDY_METADATA_KEY: yaml.safe_dump(study.resolved(), sort_keys=False).encode()}
    counts = {"ok": 0, "failed": 0, "timed out": 0}
    t0 = time.perf_counter()
    bar = tqdm(total=cfg.samples, initial=len(done), disable=not progress, unit="run", desc=study.name,
               dynamic_ncols=True)
    timing: dict[str, Any] = {"token": uuid.uuid4().hex[:12]}
    interrupted = False
    try:
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(dask_client(workers, scheduler))
            try:
                _run_all(study, plan, todo, payloads, store, client, bar, counts, out_dir, on_row, timing)
            except KeyboardInterrupt:
                interrupted = True
                store.consolidate(metadata)  # first: the finished rows are safe whatever follows
                _stop_runs(client, timing["token"])
    except KeyboardInterrupt:  # during start-up or shutdown of the cluster
        interrupted = True
    finally:
        bar.close()
    store.consolidate(metadata)
    return StudyOutcome(out_dir, cfg.samples, sum(counts.values()), counts, time.perf_counter() - t0,
                        timing.get("runs", 0.0), interrupted=interrupted)


def _stop_runs(client: Any, token: str) -> None:
    """Kill this study's running runs (their rows are not written: --resume runs them again)."""
    from vision_hover.studies.worker import stop_runs

    with contextlib.suppress(Exception):
        client.run(stop_runs, token, wait=True)


def _request(study: Study, spec: RunSpec, payloads: dict[str, Any], token: str = "") -> dict[str, Any]:
    if spec.scenario not in payloads:
        from vision_hover.config import load_raw_scenario

        payloads[spec.scenario] = (scenario_payload(spec.scenario), load_raw_scenario(spec.scenario).get("kind"))
    payload, kind = payloads[spec.scenario]
    request = {"scenario": payload, "overrides": list(spec.overrides), "seed": spec.seed,
               "keep_log": spec.index < study.config.keep_logs, "kind": kind, "token": token}
    if study.config.evaluate:
        request["evaluate"] = study.config.evaluate
    return request


def _tasks(study: Study, plan: Plan, todo: list[int], payloads: dict[str, Any]) -> Iterator[list[RunSpec]]:
    """The study's tasks, each a list of runs, as they are submitted (lazily: a study of millions of runs
    plans none ahead): with ``batch: B`` (B > 1), the runs of a kind that flies in lockstep
    (:func:`vision_hover.episode.truth_fed_batch.batchable`) grouped by ``index // B`` (a run's batch
    depends on its index alone, never on scheduling; ``todo`` is ascending), every other run a task of its
    own."""
    size = study.config.batch
    if size <= 1:
        yield from ([plan.spec(i)] for i in todo)
        return
    from vision_hover.episode.truth_fed_batch import batchable
    from vision_hover.kinds import get_kind

    lockstep: dict[Any, bool] = {}
    batch: list[RunSpec] = []
    for i in todo:
        spec = plan.spec(i)
        kind = _request(study, spec, payloads)["kind"]
        if kind not in lockstep:
            try:
                lockstep[kind] = batchable(get_kind(kind))
            except ScenarioError:
                lockstep[kind] = False  # an unknown kind fails its runs, one row each
        if not lockstep[kind]:
            yield [spec]
            continue
        if batch and batch[0].index // size != i // size:
            yield batch
            batch = []
        batch.append(spec)
    if batch:
        yield batch


def _results(fut: Any, n: int) -> list[dict[str, Any]]:
    """The results of a finished task of ``n`` runs (a failed result each where the task itself failed)."""
    try:
        out = fut.result()
        return [out] if isinstance(out, dict) else list(out)
    except Exception as exc:
        name = type(exc).__name__
        why = ("its worker died while running it, on every try (KilledWorker)" if name == "KilledWorker"
               else one_line(exc))
        return [{"status": "failed", "error": why}] * n


def _run_all(study: Study, plan: Plan, todo: list[int], payloads: dict[str, Any], store: RowStore, client: Any,
             bar: Any, counts: dict[str, int], out_dir: Path, on_row: Callable | None, timing: dict) -> None:
    from distributed import as_completed

    from vision_hover.studies.worker import run_batch_task, run_task

    kinds = sorted({_request(study, plan.spec(i), payloads)["kind"] for i in _scenario_cells(plan)} - {None})
    _warm_up(client, kinds)
    t0 = time.perf_counter()  # runs per minute from the first run on
    token = timing["token"]
    pending = iter(_tasks(study, plan, todo, payloads))
    runs_of: dict[str, list[RunSpec]] = {}
    window = max(8, WINDOW_PER_THREAD * sum(client.nthreads().values()))
    queue = as_completed()
    ran = 0

    def submit_next() -> bool:
        task = next(pending, None)
        if task is None:
            return False
        requests = [_request(study, spec, payloads, token) for spec in task]
        key = f"vh-run-{token}-{task[0].index}" + (f"-{len(task)}" if len(task) > 1 else "")
        if len(task) == 1:
            fut = client.submit(run_task, requests[0], study.config.timeout_s, key=key, pure=False)
        else:
            fut = client.submit(run_batch_task, requests, study.config.timeout_s, key=key, pure=False)
        runs_of[fut.key] = task
        queue.add(fut)
        return True

    for _ in range(window):
        if not submit_next():
            break
    for fut in queue:
        task = runs_of.pop(fut.key)
        results = _results(fut, len(task))
        fut.release()
        rows = [make_row(study, spec, result) for spec, result in zip(task, results, strict=True)]
        store.write_rows(rows)  # one file per task: its rows durable together
        for spec, result, row in zip(task, results, rows, strict=True):
            if result["status"] != "ok" or result.get("log_npz"):
                _keep_log(out_dir, spec, result)
            counts[result["status"]] += 1
            ran += 1
            timing["runs"] = time.perf_counter() - t0
            minutes = timing["runs"] / 60
            bar.set_postfix_str(f"failed {counts['failed']}, timed out {counts['timed out']}, "
                                f"{ran / max(minutes, 1e-9):.1f} runs/min", refresh=False)
            bar.update(1)
            if on_row is not None:
                on_row(row)
        submit_next()
