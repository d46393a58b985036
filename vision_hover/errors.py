"""User-facing errors: each carries one line that names what is wrong and what is allowed."""


class VisionHoverError(Exception):
    """Base of all errors the CLI reports as one line (no traceback)."""


class ScenarioError(VisionHoverError):
    """An unknown scenario, key or value."""


class DataError(VisionHoverError):
    """A bad input file: image, dataset, profile."""


class EpisodeError(VisionHoverError):
    """An episode that could not be computed with the scenario's values: its numbers left the
    model's domain (the state diverged, a law's precondition failed, a solver broke down)."""
