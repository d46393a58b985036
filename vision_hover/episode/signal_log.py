"""Time-stamped signal log, saved as a plain ``.npz`` (no pickle).

Format (docs/log_format.md): for each signal ``name`` the archive holds
``name`` (shape (N, ...), float64) and ``name.t`` (shape (N,), seconds on the
simulation clock). Names are dotted by group: ``truth.p_W``, ``meas.gyro_B``,
``est.R_WB``, ``cmd.thrust`` ...
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from vision_hover.errors import DataError

Array = np.ndarray


class SignalLog:
    """Append-only store of time-stamped samples, one stream per signal name."""

    def __init__(self) -> None:
        self._t: dict[str, list[float]] = defaultdict(list)
        self._v: dict[str, list[Array]] = defaultdict(list)
        self._frozen: dict[str, tuple[Array, Array]] | None = None

    def record(self, name: str, t: float, value: Array | float) -> None:
        """Append one sample of signal ``name`` at time ``t``."""
        self._t[name].append(float(t))
        self._v[name].append(np.array(value, dtype=float))
        self._frozen = None

    def extend(self, name: str, t: Array, values: Array) -> None:
        """Append samples of signal ``name`` at once: times ``t`` (N,), values (N, ...)."""
        values = np.array(values, dtype=float)
        if values.shape[:1] != np.shape(t):
            raise ValueError(f"signal '{name}': {np.shape(t)} times for values of shape {values.shape}")
        self._t[name].extend(np.asarray(t, dtype=float).tolist())
        self._v[name].extend(values)
        self._frozen = None

    def names(self) -> list[str]:
        """Signal names, sorted."""
        return sorted(self._t)

    def _arrays(self) -> dict[str, tuple[Array, Array]]:
        if self._frozen is None:
            self._frozen = {
                n: (np.asarray(self._t[n]), np.stack(self._v[n])) for n in self._t if self._t[n]
            }
        return self._frozen

    def get(self, name: str) -> tuple[Array, Array]:
        """``(t, values)`` of signal ``name``."""
        arrays = self._arrays()
        if name not in arrays:
            raise KeyError(f"signal '{name}' not in log; signals: {', '.join(self.names())}")
        return arrays[name]

    def __contains__(self, name: str) -> bool:
        return name in self._t

    def save(self, path: Path) -> Path:
        """Write the log as ``.npz`` (arrays only)."""
        payload: dict[str, Array] = {}
        for name, (t, v) in self._arrays().items():
            payload[name] = v
            payload[f"{name}.t"] = t
        np.savez_compressed(path, **payload)
        return path

    @classmethod
    def load(cls, path: Path) -> SignalLog:
        """Read a log written by :meth:`save`."""
        log = cls()
        try:
            with np.load(path, allow_pickle=False) as data:
                keys = set(data.files)
                for name in sorted(k for k in keys if not k.endswith(".t")):
                    if f"{name}.t" not in keys:
                        raise DataError(f"log '{path}': signal '{name}' has no '{name}.t' timestamps")
                    log._t[name] = list(data[f"{name}.t"])
                    log._v[name] = list(data[name])
        except (OSError, ValueError) as exc:
            raise DataError(f"log '{path}' is not a readable .npz signal log: {exc}") from exc
        return log
