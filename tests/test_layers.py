"""The package's layers run one way: the world knows no learner, and each layer imports only the ones below it.

    utilities (no package imports) → envs → modules, buffers → algos → config, checkpoint, loop → policies
    → trainer → entry points (train, evaluate, render, aggregate, bench, interop)

The graph is read from the source (`ast`), so a lazy import inside a function counts as much as one at the top.
"""

from __future__ import annotations

import ast
from pathlib import Path

import smaddpg_trl

ROOT = Path(smaddpg_trl.__file__).parent

LAYERS = [
    ("utilities", {"cli", "stats", "metrics", "assignment", "schedule"}),
    ("world", {"envs"}),
    ("modules", {"modules", "buffers", "flight"}),
    ("algos", {"algos"}),
    ("loop", {"config", "checkpoint", "loop"}),
    ("policies", {"policy", "scripted"}),
    ("trainer", {"trainer", "runlog"}),
    ("entry points", {"train", "evaluate", "render", "aggregate", "bench", "interop", "__init__"}),
]
LAYER = {name: i for i, (_, names) in enumerate(LAYERS) for name in names}


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["smaddpg_trl", *parts])


def imports(path: Path) -> set[str]:
    """The package modules ``path`` imports, as dotted names (relative imports resolved)."""
    me = module_name(path).split(".")
    package = me if path.name == "__init__.py" else me[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [target] if node.module else [f"{target}.{a.name}" for a in node.names]
            out |= {n for n in names if n.startswith("smaddpg_trl")}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("smaddpg_trl")}
    return out


def top(dotted: str) -> str:
    """The first-level part of the package a dotted name belongs to (``__init__`` for the package itself)."""
    parts = dotted.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def graph() -> dict[str, set[str]]:
    """First-level part -> the first-level parts it imports."""
    g: dict[str, set[str]] = {}
    for path in ROOT.rglob("*.py"):
        me = top(module_name(path))
        g.setdefault(me, set()).update(top(t) for t in imports(path) if top(t) != me)
    return g


def test_every_part_of_the_package_has_a_layer():
    assert set(graph()) <= set(LAYER), sorted(set(graph()) - set(LAYER))


def test_the_world_imports_nothing_of_the_learner():
    g = graph()
    assert g["envs"] <= LAYERS[0][1], g["envs"]


def test_imports_run_down_the_layers_only():
    upward = [(a, b) for a, deps in graph().items() for b in deps if LAYER[b] > LAYER[a]]
    assert not upward, upward


def test_the_reader_resolves_relative_imports():
    # the oracle for the graph itself: a known lazy import and a known relative one
    assert "smaddpg_trl.scripted" in imports(ROOT / "trainer.py")  # lazy, inside Trainer.__init__
    assert "smaddpg_trl.envs.env" in imports(ROOT / "scripted.py")
    assert "smaddpg_trl.envs.world" in imports(ROOT / "envs" / "env.py")
