"""Print the README's result rows from the eval*.json files under outputs/exp (mean over seeds, and
the 95% interval over seeds when there are several, `smaddpg_trl.stats`): ``python experiments/table.py [root]``."""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

from smaddpg_trl.stats import interval


def main(root: str = "outputs/exp") -> None:
    rows = defaultdict(list)
    for f in sorted(Path(root).glob("*/*/seed*/eval*.json")):
        d = json.loads(f.read_text())
        exp, algo = f.parts[-4], f.parts[-3]
        rows[(exp, algo, f.stem, d["n_agents"])].append(d)
    print("| experiment | algo | eval | N | seeds | success % | adv success % | reward | arrived % | collisions |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for (exp, algo, ev, n), ds in sorted(rows.items()):
        def cell(k, scale=100.0, fmt="{:.1f}", ds=ds):
            xs = [d[k] for d in ds if k in d]
            if not xs:
                return "–"
            if len(xs) == 1:  # one seed: the evaluation's own interval over its episodes
                m, (lo, hi) = xs[0], ds[0][k + "_ci95"]
            else:  # over seeds: Student's t; a rate's (scale 100) bounds clipped to [0, 1]
                m, lo, hi = interval(xs, rate=scale == 100.0)
            return fmt.format(m * scale) + f" [{fmt.format(lo * scale)}, {fmt.format(hi * scale)}]"
        print(f"| {exp} | {algo} | {ev} | {n} | {len(ds)} | {cell('success')} | {cell('adv_success')} | "
              f"{cell('reward', 1.0)} | {cell('arrived')} | {cell('collisions', 1.0)} |")


if __name__ == "__main__":
    main(*sys.argv[1:])
