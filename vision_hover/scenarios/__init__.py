"""Scenarios: the built-in YAML files (``*.yaml`` here), their schemas, and the loader.

A layer of its own, above world/perception/estimation/control and below the drivers (datasets,
evaluation, episode, studies, runner, cli): the schemas (:mod:`.base`, :mod:`.sections`,
:mod:`.vision`, :mod:`.truth_fed`), what a vision scenario assembles onboard
(:mod:`.vision_assembly`), and :func:`.loader.load_scenario`, which reads and validates a scenario
without importing the episode that runs it (:data:`.loader.SCHEMAS`).
"""
