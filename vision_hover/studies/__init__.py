"""Studies: Monte Carlo runs and parameter sweeps of a scenario on Dask, one Parquet row per run.

A study file (``builtin/*.yaml`` or any YAML file, docs/studies.md) names a base scenario, its
overrides, the axes to sweep or draw, the metrics to report and a success criterion.

Modules, each with one job:

- :mod:`.schema`: the study file, validated (one line naming a bad key);
- :mod:`.values`: scenario values as ``--set`` text that YAML reads back bit for bit;
- :mod:`.sampling`: run index -> sampled parameters, scenario seed, overrides, reproduce line;
- :mod:`.execute`: the one seam to the simulator (``run_scenario``);
- :mod:`.child`, :mod:`.worker`: a run in a child process of the Dask worker, with its timeout;
- :mod:`.table`: rows written as runs finish, consolidated into ``results.parquet``;
- :mod:`.engine`: the Dask cluster, submission, retries, progress, resume;
- :mod:`.stats`, :mod:`.report`: Wilson intervals, quantiles, ``report.md`` and its figures;
- :mod:`.cli`: the ``study``, ``studies`` and ``study-report`` commands.
"""
