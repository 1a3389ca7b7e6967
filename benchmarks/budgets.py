"""The project's static budgets, checked: exits 1 where one fails.

    python benchmarks/budgets.py [--max-total 6500] [--max-module 400]

- the package's size: every line of ``smaddpg_trl/**/*.py`` (``wc -l``), and its largest modules;
- the import graph of the package's first-level parts, in layer order: each part may import only parts of the
  layers below it (``tests/test_layers.py`` holds the layers and reads the graph with ``ast``, so a lazy import
  inside a function counts as much as one at the top).

Not checked here: ``duplicates --change`` (a separate tool) is clean for every change.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "smaddpg_trl"
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]  # this checkout's package, and the layers' one definition

from test_layers import LAYER, LAYERS, graph  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--max-total", type=int, default=6500)
    p.add_argument("--max-module", type=int, default=400)
    a = p.parse_args(argv)
    failed = []
    sizes = {str(f.relative_to(ROOT)): len(f.read_text().splitlines()) for f in sorted(PACKAGE.rglob("*.py"))}
    total = sum(sizes.values())
    print(f"package lines (smaddpg_trl/**/*.py): {total:,} (budget {a.max_total:,}): "
          f"{'ok' if total <= a.max_total else 'OVER'}")
    if total > a.max_total:
        failed.append("package lines")
    print(f"\nlargest modules (budget ~{a.max_module} lines each):")
    for f, n in sorted(sizes.items(), key=lambda x: -x[1])[:10]:
        print(f"  {n:5d}  {f}{'  OVER' if n > a.max_module else ''}")
    over = [f for f, n in sizes.items() if n > a.max_module]
    if over:
        failed.append(f"modules over {a.max_module} lines: {', '.join(over)}")
    g = graph()
    print("\nimport graph, layer by layer (a part -> the parts it imports):")
    for i, (layer, names) in enumerate(LAYERS):
        for name in sorted(names & set(g)):
            deps = sorted(g[name], key=lambda d: (LAYER.get(d, -1), d))
            print(f"  {i} {layer:<12} {name:<11} -> {', '.join(deps) or '(nothing of the package)'}")
    unknown = sorted(set(g) - set(LAYER))
    upward = sorted((x, d) for x, deps in g.items() for d in deps if x in LAYER and LAYER.get(d, -1) > LAYER[x])
    if unknown:
        failed.append(f"parts without a layer: {unknown}")
    if upward:
        failed.append("imports up the layers: " + ", ".join(f"{x} -> {d}" for x, d in upward))
    print(f"one way (every import to a lower layer): {'ok' if not (unknown or upward) else 'NO'}")
    print("\nnot checked here: `duplicates --change` clean")
    if failed:
        print("\nbudgets failed: " + "; ".join(failed))
        return 1
    print("\nevery budget checked here holds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
