"""YAML as the project reads it: PyYAML's safe loader, with the floats of YAML 1.2.

PyYAML implements YAML 1.1, whose float needs a dot and a signed exponent: it reads ``1e-9``,
``2e-4`` or ``1.0e4`` as the *strings* '1e-9', '2e-4', '1.0e4'. A scenario survives that (its
pydantic models take a numeric string for a float), but a mapping read as plain data does not: a
study's gain grid of ``[2e-4]`` was refused as "not a number". :class:`Loader` adds YAML 1.2's
exponent forms to the safe loader, so every file, ``--set`` value and stored study the project
reads gives a float for them. Nothing else changes: ``1_000``, ``.5``, ``0x1f``, ``1:30``,
``.inf`` and plain words resolve as the safe loader resolves them.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
"""The floats with an exponent that YAML 1.1 misses (no dot, or no sign after the e); the safe
loader's own float pattern is tried first and keeps the rest."""


class Loader(yaml.SafeLoader):
    """:class:`yaml.SafeLoader` with YAML 1.2's exponent floats (module docstring)."""


Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789."))


def load(text: str) -> Any:
    """Parse one YAML document with :class:`Loader` (raises what ``yaml.safe_load`` raises)."""
    return yaml.load(text, Loader=Loader)


def compose(text: str) -> Any:
    """The node tree of one document, with :class:`Loader`'s resolvers (for error positions)."""
    return yaml.compose(text, Loader=Loader)
