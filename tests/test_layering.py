"""The import picture of docs/architecture.md, enforced.

Two checks: a static one over every ``import`` statement in the package (module level and inside
functions alike: a deferred import is still a dependency), and a dynamic one that imports the
lower layers in a fresh interpreter and looks at what got loaded. A new import that crosses a
layer the wrong way fails here with the module, the import and the rule.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "vision_hover"

# Stages that consume messages: they never reach down into the simulator or up into the drivers.
_DRIVERS = ("episode", "datasets", "evaluation", "studies", "hybrid", "runner", "record", "cli", "kinds", "testing")
# The runner (systems) and the scenarios (schemas, loader, the vision assembly) sit above the world
# and the stages and below every driver: datasets and evaluation read scenarios through them, not through episodes.
_ABOVE_WORLD = ("systems", "scenarios", *_DRIVERS)
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "messages": ("*",),  # numpy only
    "geometry": ("world", "perception", "estimation", "control", *_ABOVE_WORLD),
    "perception": ("world", *_ABOVE_WORLD),
    "estimation": ("world", *_ABOVE_WORLD),
    "control": ("world", "perception", *_ABOVE_WORLD),
    "world": ("perception", "estimation", "control", "config", *_ABOVE_WORLD),
    # the runner wires world, perception, estimation and control together; the episodes drive it
    "systems": ("scenarios", *_DRIVERS),
    "scenarios": _DRIVERS,
    "datasets": ("episode", "studies", "runner", "record", "cli", "kinds", "hybrid", "testing"),
    "evaluation": ("episode", "studies", "runner", "record", "cli", "kinds", "hybrid", "testing"),
}
"""Layer (first component under vision_hover) -> the layers it must not import."""

FORBIDDEN_THIRD_PARTY: dict[str, tuple[str, ...]] = {
    "messages": ("*",),
    "geometry": ("pybullet",),
    "perception": ("pybullet",),
    "estimation": ("pybullet",),
    "control": ("pybullet",),
}

ALLOWED_TODAY: dict[tuple[str, str], str] = {}
"""Crossings that remain, ``(module, imported module) -> reason``; none today (the scenario schemas
and the onboard assembly live in scenarios/, the record command in record.py). Each must still be
in use: when one goes, delete its line."""

STDLIB = set(sys.stdlib_module_names) | {"__future__"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str) -> list[tuple[int, str]]:
    """(line, imported module) for every import in module ``name``: package modules relative to
    vision_hover (``a.b``), others by their top-level name prefixed with ``:``."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(), str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(["vision_hover", *package[: len(package) - node.level + 1]])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            targets = [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            if target.startswith("vision_hover."):
                inner = target.removeprefix("vision_hover.")
                while inner and inner not in MODULES:  # 'pkg.module.name' -> 'pkg.module'
                    inner = inner.rpartition(".")[0]
                if inner and inner != name:
                    found.append((node.lineno, inner))
            elif target.split(".")[0] != "vision_hover":
                found.append((node.lineno, ":" + target.split(".")[0]))
    return found


def _file(module: str) -> str:
    return MODULES[module].relative_to(PACKAGE.parent).as_posix()


def _layer(module: str) -> str:
    return module.split(".")[0]


def test_no_module_imports_across_a_forbidden_layer():
    used_allowances = set()
    problems = []
    for name in sorted(MODULES):
        layer = _layer(name)
        for line, target in _imports(name):
            if target.startswith(":"):
                third = target[1:]
                rules = FORBIDDEN_THIRD_PARTY.get(layer, ())
                if ("*" in rules and third not in STDLIB and third != "numpy") or third in rules:
                    problems.append(f"{_file(name)}:{line} imports {third} (layer '{layer}' must not)")
                continue
            if _layer(target) == "testing" and layer != "testing":
                problems.append(f"{_file(name)}:{line} imports the test harness {target}")
                continue
            rules = FORBIDDEN.get(layer, ())
            if _layer(target) != layer and ("*" in rules or _layer(target) in rules):
                if (name, target) in ALLOWED_TODAY:
                    used_allowances.add((name, target))
                    continue
                problems.append(f"{_file(name)}:{line} imports vision_hover.{target} "
                                f"(layer '{layer}' must not import '{_layer(target)}')")
    assert not problems, "\n".join(problems)
    stale = set(ALLOWED_TODAY) - used_allowances
    assert not stale, f"allowances no longer needed (delete them): {sorted(stale)}"


def test_no_import_cycles():
    """No cycle among the package's modules, counting imports inside functions too."""
    graph = {name: {t for _, t in _imports(name) if not t.startswith(":")} for name in MODULES}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_relative_and_deferred_imports():
    """The static check is only as good as its parser: a deferred import and a package-relative
    one are both seen (the episode imports its metrics inside a function)."""
    assert any(t == "episode.vision_metrics" for _, t in _imports("episode.vision"))
    assert any(t == "perception.window_kernels" for _, t in _imports("perception.pipeline"))
    assert any(t == ":pybullet" for _, t in _imports("world.scene"))


@pytest.mark.parametrize("layers", [("perception", "estimation", "control", "geometry", "messages")])
def test_the_lower_layers_load_without_the_simulator(layers):
    """Importing every module of the stages that consume messages, in a fresh interpreter,
    loads neither PyBullet nor any module of the world, episode, dataset or study layers."""
    names = sorted(f"vision_hover.{n}" for n in MODULES if _layer(n) in layers)
    probe = (
        "import importlib, sys\n"
        f"for n in {names!r}: importlib.import_module(n)\n"
        "bad = sorted(m for m in sys.modules if m == 'pybullet' or m.split('.')[:2] in "
        "[['vision_hover', l] for l in ('world', 'systems', 'scenarios', 'episode', 'datasets', "
        "'evaluation', 'studies', 'testing', 'runner')])\n"
        "print(repr(bad))\n"
    )
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", proc.stdout
