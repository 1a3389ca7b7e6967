"""One benchmark, this tree against another checkout, in alternating rounds.

    python benchmarks/paired.py --against /work/base [--rounds 7] -- python benchmarks/measure.py train --algo smaddpg

Each round runs the command once with ``PYTHONPATH=<this tree>`` and once with ``PYTHONPATH=<the other checkout>``
(the order flipped every round; cwd is this tree, so the measuring code is the same for both), reads the JSON object
on its last output line, and prints, for every number in it, each side's median and the median of the per-round
ratios this / other with its quartiles. On a machine whose speed drifts between processes, pairing the rounds
cancels most of the drift. ``--env VAR=VALUE`` sets a variable for both sides.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from common import HERE, paired

ratio_stats = paired  # the median and quartiles of per-round ratios, as `measure.py ratio` reports its blocks


def run(cmd: list[str], env: dict[str, str]) -> dict[str, float]:
    """Run ``cmd`` in this tree with ``env`` added; the numbers of the JSON object on its last output line."""
    out = subprocess.run(cmd, cwd=HERE, capture_output=True, text=True, check=False, env={**os.environ, **env})
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({env}):\n{out.stderr[-2000:]}")
    d = json.loads(out.stdout.strip().splitlines()[-1])
    return {k: float(v) for k, v in (d.items() if isinstance(d, dict) else [("value", d)])
            if isinstance(v, (int, float))}


def alternate(sides: list[Callable[[], dict[str, float]]], rounds: int) -> list[list[dict[str, float]]]:
    """Every side once a round, in an order flipped every round; each side's results, round by round."""
    got: list[list[dict]] = [[] for _ in sides]
    for rnd in range(rounds):
        for i in range(len(sides)) if rnd % 2 == 0 else reversed(range(len(sides))):
            got[i].append(sides[i]())
    return got


def summary(new: list[dict], old: list[dict]) -> dict[str, tuple[float, float, float, float, float]]:
    """``{key: (median new, median old, ratio, q1, q3)}`` for every number both sides report."""
    keys = [k for k in new[0] if all(k in g for g in new + old)]
    return {k: (statistics.median(g[k] for g in new), statistics.median(g[k] for g in old),
                *ratio_stats([g[k] for g in new], [g[k] for g in old])) for k in keys}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--against", required=True, type=Path, help="the other checkout (its repository root)")
    p.add_argument("--rounds", type=int, default=7)
    p.add_argument("--env", action="append", default=[], help="VAR=VALUE for both sides (repeatable)")
    p.add_argument("cmd", nargs=argparse.REMAINDER, help="-- the command (its last line: a JSON object)")
    a = p.parse_args(argv)
    cmd = a.cmd[1:] if a.cmd[:1] == ["--"] else a.cmd
    if not cmd or a.rounds < 1 or not (a.against / "smaddpg_trl").is_dir():
        p.error("needs --rounds >= 1, --against a checkout with smaddpg_trl/, and a command after --")
    env = dict(kv.split("=", 1) for kv in a.env)
    shown = " ".join(cmd)
    cmd = [sys.executable if c == "python" else c for c in cmd]
    trees = (HERE, a.against.resolve())
    got = alternate([lambda t=t: run(cmd, {**env, "PYTHONPATH": str(t)}) for t in trees], a.rounds)
    res = summary(*got)
    print(f"# {shown}: this tree ({HERE}) against {trees[1]}, {a.rounds} rounds, the order flipped every round; "
          f"environment of both: {env or 'unchanged'}")
    print("\n| value | this tree (median) | other (median) | this / other (median of the rounds) | quartiles |")
    print("|---|---:|---:|---:|---|")
    for k, (m0, m1, r, q1, q3) in res.items():
        print(f"| {k} | {m0:.4g} | {m1:.4g} | {r:.3f} | {q1:.3f}–{q3:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
