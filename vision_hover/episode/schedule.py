"""Multi-rate scheduling on the one simulation clock."""

from __future__ import annotations


class RateSchedule:
    """Fires at t = 0, 1/rate, 2/rate, ... on a fixed-step clock: ``due(t)`` is True at the
    first physics step at or after each sample instant (jitter below one physics step)."""

    def __init__(self, rate_hz: float, eps: float = 1e-9) -> None:
        self.period = 1.0 / float(rate_hz)
        self._next = 0.0
        self._eps = eps

    def due(self, t: float) -> bool:
        if t + self._eps >= self._next:
            self._next += self.period
            while self._next <= t + self._eps:  # physics slower than this rate: skip missed instants
                self._next += self.period
            return True
        return False
