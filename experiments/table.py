"""The rows of an artefact's records, ``<dir>/<row>/seed<S>/eval*.json`` (and single-file ``<dir>/*/<name>.json``).

    python experiments/table.py experiments/results/table3
    python experiments/table.py paired experiments/results/collision_free communication_n6_paper communication_n6 \
        [--seeds 0,1,2] [--keys success,collisions]

The first prints, for every row and evaluation file, each seed's value and the mean over seeds with its 95% interval
(Student's t; a rate's bounds clipped to [0, 100] %), and each seed's training wall time (``metrics.csv``'s
``wall_s``). ``paired`` compares two rows over the seeds both have: each seed's pair, each row's mean with its
interval, and the paired difference B - A with its interval (the seed is the unit of replication; pairing removes
what a seed does to both alike); for a count (contacts) also A / B.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from collections import defaultdict
from pathlib import Path

from smaddpg_trl.stats import interval

RATES = {"success", "adv_success", "arrived", "assign_acc", "adv_assign_acc", "goal_nearest", "collision_free",
         "collision_free_agents"}
KEYS = ("success", "adv_success", "collision_free", "collisions", "assign_ratio", "nearest_ratio", "random_ratio",
        "assign_acc", "adv_assign_acc", "goal_nearest", "goal_dist", "adv_goal_dist", "min_separation")
COUNTS = ("collisions", "pseudo_collisions")


def records(root: Path) -> dict[tuple[str, str], dict[int, dict]]:
    """``{(row, eval file): {seed: its json}}`` for every ``<root>/<row>/seed<S>/eval*.json``."""
    rows: dict = defaultdict(dict)
    for f in sorted(root.glob("*/seed*/eval*.json")):
        m = re.fullmatch(r"seed(\d+)", f.parent.name)
        if m:
            rows[f.parent.parent.name, f.name][int(m.group(1))] = json.loads(f.read_text())
    return rows


def wall(run: Path) -> float | None:
    """The training's wall time in seconds: the last ``wall_s`` of its ``metrics.csv``."""
    f = run / "metrics.csv"
    if not f.exists():
        return None
    with f.open() as fh:
        rows = list(csv.DictReader(fh))
    last = rows[-1] if rows else None
    return float(last["wall_s"]) if last and last.get("wall_s") else None


def fmt(k: str, x: float) -> str:
    return f"{100 * x:.1f}" if k in RATES else f"{x:.2f}"


def cell(k: str, xs: list[float]) -> str:
    each = " / ".join(fmt(k, x) for x in xs)
    if len(xs) < 2:
        return each
    m, lo, hi = interval(xs, rate=k in RATES)
    return f"{each} -> {fmt(k, m)} [{fmt(k, lo)}, {fmt(k, hi)}]"


def table(root: Path) -> None:
    for (row, name), seeds in sorted(records(root).items()):
        order = sorted(seeds)
        cells = [f"{k}{' %' if k in RATES else ''} {cell(k, [seeds[s][k] for s in order])}"
                 for k in KEYS if all(k in seeds[s] for s in order)]
        walls = [wall(root / row / f"seed{s}") for s in order] if name == "eval.json" else []
        if walls and all(w is not None for w in walls):
            cells.append("wall s " + " / ".join(f"{w:,.0f}" for w in walls))
        print(f"{row} [{name}] (seeds {', '.join(map(str, order))}): " + "; ".join(cells))
    for f in sorted(root.glob("*/*.json")):  # single-file records (the scripted baseline's)
        d = json.loads(f.read_text())
        cells = [f"{k}{' %' if k in RATES else ''} {fmt(k, d[k])}" for k in KEYS if k in d]
        print(f"{f.parent.name}/{f.stem}: " + "; ".join(cells))


def paired(root: Path, a: str, b: str, keys: list[str], only: set[int] | None = None) -> None:
    rows = records(root)
    ra, rb = rows.get((a, "eval.json"), {}), rows.get((b, "eval.json"), {})
    seeds = [s for s in sorted(set(ra) & set(rb)) if only is None or s in only]
    if len(seeds) < 2:
        raise SystemExit(f"table.py paired: need >= 2 seeds that both {a} and {b} have, found {seeds}")
    print(f"seeds {seeds}: A = {a}, B = {b}")
    for k in keys:
        rate, count = k in RATES, k.startswith(COUNTS)
        scale = 100.0 if rate else 1.0
        xa, xb = [ra[s][k] for s in seeds], [rb[s][k] for s in seeds]
        d = [y - x for x, y in zip(xa, xb)]
        print(f"\n{k}{' (%)' if rate else ''}")
        for s, x, y, di in zip(seeds, xa, xb, d):
            ratio = f"  A/B {x / y:.1f}x" if count and y else ""
            print(f"  seed {s}: A {scale * x:.2f}  B {scale * y:.2f}  B-A {scale * di:+.2f}{ratio}")
        (ma, la, ha), (mb, lb, hb), (md, ld, hd) = interval(xa, rate), interval(xb, rate), interval(d)
        print(f"  mean A {scale * ma:.2f} [{scale * la:.2f}, {scale * ha:.2f}]  "
              f"B {scale * mb:.2f} [{scale * lb:.2f}, {scale * hb:.2f}]")
        print(f"  paired B-A {scale * md:+.2f} [{scale * ld:+.2f}, {scale * hd:+.2f}]"
              + (f"  A/B of the means {ma / mb:.1f}x" if count and mb else ""))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("args", nargs="+", help="DIR, or: paired DIR ROW_A ROW_B")
    p.add_argument("--keys", default="success,collisions,collision_free", help="paired: the eval.json keys")
    p.add_argument("--seeds", default="", help="paired: only these seeds (e.g. 0,1,2); default every shared one")
    a = p.parse_args(argv)
    if a.args[0] == "paired":
        if len(a.args) != 4:
            p.error("paired takes DIR ROW_A ROW_B")
        only = {int(x) for x in a.seeds.split(",")} if a.seeds else None
        paired(Path(a.args[1]), a.args[2], a.args[3], a.keys.split(","), only)
    elif len(a.args) == 1:
        table(Path(a.args[0]))
    else:
        p.error("give one records directory, or: paired DIR ROW_A ROW_B")


if __name__ == "__main__":
    main()
