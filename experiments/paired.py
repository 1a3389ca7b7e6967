"""Two recipes over the same seeds, seed by seed (issue 11's "success not lower" for communication):

    python experiments/paired.py experiments/results/issue11 comm_headline comm_flightcf_m1 [--keys success,collisions]

Reads ``<root>/<A>_s<seed>/eval.json`` and ``<root>/<B>_s<seed>/eval.json`` for every seed both have and prints each
seed's pair, each recipe's mean over seeds with its 95% interval, and the paired difference B − A with its 95%
interval (Student's t over the seeds' differences: the seed is the unit of replication, and pairing removes what a
seed does to both recipes alike); for a count (contacts) also the ratio A / B per seed and of the means."""

from __future__ import annotations

import argparse
from pathlib import Path

from seeds_table import seed_records  # experiments/: the same ``<row>_s<seed>`` record naming

from smaddpg_trl.stats import interval

RATES = {"success", "arrived", "collision_free", "collision_free_agents", "adv_success"}
COUNTS = ("collisions", "pseudo_collisions")  # per-episode counts: their ratio A / B is printed too


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("root", type=Path)
    p.add_argument("a", help="the reference recipe's record prefix (<a>_s<seed>)")
    p.add_argument("b", help="the recipe compared with it")
    p.add_argument("--keys", default="success,collisions,collision_free")
    p.add_argument("--seeds", default="",
                   help="only these seeds (e.g. 0,1,2: the issue's bar); default every shared one")
    args = p.parse_args(argv)
    rows = seed_records(args.root)
    ra, rb = rows.get(args.a, {}), rows.get(args.b, {})
    seeds = sorted(set(ra) & set(rb))
    if args.seeds:
        wanted = {int(x) for x in args.seeds.split(",")}
        seeds = [s for s in seeds if s in wanted]
    if len(seeds) < 2:
        raise SystemExit(f"paired.py: need >= 2 seeds that both {args.a} and {args.b} have, found {seeds}")
    print(f"seeds {seeds}: A = {args.a}, B = {args.b}")
    for k in args.keys.split(","):
        rate, count = k in RATES, k.startswith(COUNTS)
        scale = 100.0 if rate else 1.0
        xa, xb = [ra[s][k] for s in seeds], [rb[s][k] for s in seeds]
        d = [b - a for a, b in zip(xa, xb)]
        print(f"\n{k}{' (%)' if rate else ''}")
        for s, a, b, di in zip(seeds, xa, xb, d):
            ratio = f"  A/B {a / b:.1f}x" if count and b else ""
            print(f"  seed {s}: A {scale * a:.2f}  B {scale * b:.2f}  B-A {scale * di:+.2f}{ratio}")
        (ma, la, ha), (mb, lb, hb) = interval(xa, rate), interval(xb, rate)
        md, ld, hd = interval(d)
        print(f"  mean A {scale * ma:.2f} [{scale * la:.2f}, {scale * ha:.2f}]  "
              f"B {scale * mb:.2f} [{scale * lb:.2f}, {scale * hb:.2f}]")
        print(f"  paired B-A {scale * md:+.2f} [{scale * ld:+.2f}, {scale * hd:+.2f}]"
              + (f"  A/B of the means {ma / mb:.1f}x" if count and mb else ""))


if __name__ == "__main__":
    main()
