"""How saturated each learner's greedy actions are: the share of action entries with |tanh| > 0.99 over one greedy
round, for every run given (a run dir or an exported policy).

    python experiments/saturation.py experiments/policies/table3/*/seed* [--envs 64] [--seed 4242]

A DDPG actor whose pre-tanh outputs grow far past 3 gets no gradient through its tanh, so the critic can no longer
turn it: a run whose cooperators all saturate flies one fixed command (out of the arena) for the rest of training.
``algo.action_reg`` (Lowe et al.'s pre-tanh penalty) is the remedy measured in docs/results.md. Prints a markdown
table, one row per run, one column per side/group.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from smaddpg_trl.policy import Policy

EDGE = 2.6467  # atanh(0.99)


def saturation(run: Path, envs: int, seed: int) -> dict[str, float]:
    pol, n, _ = Policy.load(run, envs, seed)
    shares: dict[str, list[torch.Tensor]] = {}
    for side, algo in pol.algos.items():
        for g, lr in algo.learners.items():
            def act(td, explore, lr=lr, act=lr.act, key=f"{side}/{g}"):
                with torch.no_grad():  # the pre-tanh actions greedy acting takes (the policy average if it has one)
                    shares.setdefault(key, []).append(lr.pre_action(td, lr.ema).abs().gt(EDGE).float().mean())
                return act(td, explore)
            lr.act = act
    pol.rollout(torch.full((envs,), n))
    return {k: torch.stack(v).mean().item() for k, v in shares.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--seed", type=int, default=4242)
    a = p.parse_args()
    torch.set_num_threads(1)
    rows = {str(r): saturation(r, a.envs, a.seed) for r in a.runs}
    cols = sorted({k for v in rows.values() for k in v})
    print("| run | " + " | ".join(cols) + " |\n|---|" + "---:|" * len(cols))
    for r, v in rows.items():
        print(f"| `{r}` | " + " | ".join(f"{v[c]:.3f}" if c in v else "" for c in cols) + " |")


if __name__ == "__main__":
    main()
