"""Print the README's result rows from the eval*.json files under outputs/exp (mean over seeds, and
the spread over seeds when there are several): ``python experiments/table.py [root]``."""

from __future__ import annotations

import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def main(root: str = "outputs/exp") -> None:
    rows = defaultdict(list)
    for f in sorted(Path(root).glob("*/*/seed*/eval*.json")):
        d = json.loads(f.read_text())
        exp, algo = f.parts[-4], f.parts[-3]
        rows[(exp, algo, f.stem, d["n_agents"])].append(d)
    print("| experiment | algo | eval | N | seeds | success % | adv success % | reward | arrived % | collisions |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for (exp, algo, ev, n), ds in sorted(rows.items()):
        def cell(k, scale=100.0, fmt="{:.1f}"):
            xs = [d[k] * scale for d in ds if k in d]
            if not xs:
                return "–"
            if len(xs) == 1:
                lo, hi = ds[0][k + "_ci95"]
                return fmt.format(xs[0]) + f" [{fmt.format(lo * scale)}, {fmt.format(hi * scale)}]"
            return fmt.format(statistics.mean(xs)) + " ± " + fmt.format(statistics.stdev(xs))
        print(f"| {exp} | {algo} | {ev} | {n} | {len(ds)} | {cell('success')} | {cell('adv_success')} | "
              f"{cell('reward', 1.0)} | {cell('arrived')} | {cell('collisions', 1.0)} |")


if __name__ == "__main__":
    main(*sys.argv[1:])
