"""Training frames/s of our MADDPG against BenchMARL's at the same work, alternated in one sitting.

    python benchmarks/benchmarl.py --benchmarl-python ../anchor-bm/bin/python \
        [--anchor ../shared/anchors/benchmarl_maddpg_same_work.py] [--rounds 3]

BenchMARL 1.5's MADDPG on VMAS ``simple_adversary`` (6 + 1 agents, 40-step episodes, 2x64 networks, 60 frames per
update of minibatch 1024; the anchor script, in its own venv) beside ``measure.py train --algo maddpg`` (deception,
6 + 1 agents, the pinned 2x64 work, 64 frames per update of minibatch 1024), each once a round, the order flipped
every round; prints each side's median and the median of the rounds' ratios with its quartiles.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from common import HERE
from paired import alternate, ratio_stats, run


def anchor_fps(python: str, script: str) -> dict[str, float]:
    """Frames/s of the anchor, from its last ``BENCHMARL ... -> X frames/s`` line."""
    out = subprocess.run([python, script, "6", "64"], capture_output=True, text=True, check=True)
    line = [x for x in out.stdout.splitlines() if x.startswith("BENCHMARL")][-1]
    return {"fps": float(line.rsplit("->", 1)[1].split()[0].replace(",", ""))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--benchmarl-python", required=True)
    p.add_argument("--anchor", default=str(HERE.parent / "shared" / "anchors" / "benchmarl_maddpg_same_work.py"))
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args(argv)
    ours = [sys.executable, str(HERE / "benchmarks" / "measure.py"), "train", "--algo", "maddpg", "--rounds", "2"]
    bm, us = alternate([lambda: anchor_fps(a.benchmarl_python, a.anchor),
                        lambda: run(ours, {"PYTHONPATH": str(HERE)})], a.rounds)
    ratio, q1, q3 = ratio_stats([x["fps"] for x in us], [x["fps"] for x in bm])
    each = [", ".join(f"{x['fps']:,.0f}" for x in side) for side in (bm, us)]
    print(f"BenchMARL MADDPG {each[0]} frames/s; ours {each[1]}; ours / BenchMARL {ratio:.2f}x ({q1:.2f}–{q3:.2f}), "
          f"{a.rounds} alternated rounds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
