"""Per-seed and over-seed rows of the README's result tables from run records named ``<row>_s<seed>``:

    python experiments/seeds_table.py experiments/results/issue9 [eval.json]

For every row: each seed's value and the mean over seeds with its 95% interval (Student's t, a rate's
bounds clipped to [0, 1]; `smaddpg_trl.stats`)."""

from __future__ import annotations

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

from smaddpg_trl.stats import interval

KEYS = (("success", True), ("adv_success", True), ("assign_ratio", False), ("assign_acc", True),
        ("adv_assign_acc", True), ("goal_dist", False), ("adv_goal_dist", False))


def seed_records(root: str | Path, name: str = "eval.json") -> dict[str, dict[int, dict]]:
    """``{row: {seed: <root>/<row>_s<seed>/<name> as read}}`` for every record named by the seed naming."""
    rows = defaultdict(dict)
    for f in sorted(Path(root).glob(f"*_s[0-9]*/{name}")):
        m = re.fullmatch(r"(.+)_s(\d+)", f.parent.name)
        if m is None:  # a record outside the seed naming (a rerun, an ablation): not a seed row
            continue
        rows[m.group(1)][int(m.group(2))] = json.loads(f.read_text())
    return rows


def main(root: str, name: str = "eval.json") -> None:
    for row, seeds in sorted(seed_records(root, name).items()):
        cells = []
        for k, rate in KEYS:
            xs = [seeds[s][k] for s in sorted(seeds) if k in seeds[s]]
            if not xs:
                continue
            scale, fmt = (100, "{:.1f}") if rate else (1, "{:.2f}")
            each = " / ".join(fmt.format(x * scale) for x in xs)
            if len(xs) > 1:
                m, lo, hi = interval(xs, rate=rate)
                each += f" → {fmt.format(m * scale)} [{fmt.format(lo * scale)}, {fmt.format(hi * scale)}]"
            cells.append(f"{k} {each}")
        print(f"{row} (seeds {', '.join(map(str, sorted(seeds)))}): " + "; ".join(cells))


if __name__ == "__main__":
    main(*sys.argv[1:])
