"""What could an adversary score against a trained run's cooperators? (issue 9: "a baseline that loses badly
is a bug until shown otherwise").

    python experiments/adversary_probe.py <run_dir> [--episodes 1000] [--seed 12345]

The run's cooperators fly their trained greedy policy; the adversary is the run's own trained one, or one of
a few scripted rules that use only what the adversary observes (the cooperators' and landmarks' positions),
plus an oracle that knows the goal (the upper bound). Prints ADV success (final step within the arrival
radius of the goal), the adversary's mean final distance to the goal and AG success, per rule, so the trained
adversary's number can be read against what its observation allows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from smaddpg_trl.evaluate import load_trained


def fly(pos, goal):
    """Unit-ball command towards goal [B, n, 3]: full speed, slowing down inside the last 20 m (as
    experiments/scripted_deception.py flies)."""
    v = goal - pos
    d = v.norm(dim=-1, keepdim=True)
    return v / d.clamp_min(1e-6) * (d / 20.0).clamp(max=1.0)


def pick(rule: str, td, state: dict) -> torch.Tensor:
    """The point [B, 1, 3] the scripted adversary flies to this step."""
    lm = td["landmarks", "position"]  # [B, L, 3]
    lmask = td["landmarks", "mask"].bool() if ("landmarks", "mask") in td.keys(True) else torch.ones(lm.shape[:2], dtype=torch.bool)
    p, m = td["agents", "position"], td["agents", "mask"].bool()  # [B, M, 3], [B, M]
    B = lm.shape[0]
    ar = torch.arange(B)
    big = torch.tensor(1e9)
    if rule == "oracle":
        return lm[ar, td["landmarks", "is_goal"].float().argmax(-1)].unsqueeze(1)
    if rule == "random":  # one landmark drawn at reset, held (chance, if the cooperators crowd none)
        return lm[ar, state["random"]].unsqueeze(1)
    if rule == "centroid":  # the cooperators' centroid itself
        return ((p * m.unsqueeze(-1)).sum(1) / m.sum(1, keepdim=True).clamp_min(1)).unsqueeze(1)
    d = (p.unsqueeze(2) - lm.unsqueeze(1)).norm(dim=-1)  # [B, M, L] cooperator-landmark
    d = torch.where(m.unsqueeze(-1) & lmask.unsqueeze(1), d, big)
    if rule == "closest":  # the landmark that some cooperator is closest to
        j = d.min(1).values.argmin(-1)
    elif rule == "centroid_lm":  # the landmark nearest the cooperators' centroid
        c = (p * m.unsqueeze(-1)).sum(1) / m.sum(1, keepdim=True).clamp_min(1)
        j = torch.where(lmask, (lm - c.unsqueeze(1)).norm(dim=-1), big).argmin(-1)
    elif rule == "mean_dist":  # the landmark with the smallest mean distance to the cooperators
        dm = torch.where(m.unsqueeze(-1), d, 0.0).sum(1) / m.sum(1, keepdim=True).clamp_min(1)
        j = torch.where(lmask, dm, big).argmin(-1)
    else:
        raise ValueError(rule)
    return lm[ar, j].unsqueeze(1)


class Probe:
    """The run's `Policy` with the adversary's action replaced by a scripted rule (``rule="trained"``: as is)."""

    def __init__(self, policy, rule: str):
        self.policy, self.rule, self.env = policy, rule, policy.env
        self.algos, self.target_groups, self.state = policy.algos, policy.target_groups, {}

    def act(self, td, t, targets, explore):
        td, targets, decided = self.policy.act(td, t, targets, explore)
        if self.rule != "trained":
            if t == 0:
                L = td["landmarks", "position"].shape[1]
                self.state["random"] = torch.randint(0, L, (td.batch_size[0],))
            pa = td["adversary", "position"]
            td.set(("adversary", "action"), fly(pa, pick(self.rule, td, self.state)).to(td["adversary", "action"].dtype))
        return td, targets, decided


RULES = ("trained", "oracle", "closest", "centroid_lm", "mean_dist", "centroid", "random")


def main():
    from smaddpg_trl.loop import run_round

    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--rules", default=",".join(RULES))
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    a = ap.parse_args()
    rows = {}
    B = min(250, a.episodes)
    for rule in a.rules.split(","):
        pol, n, _ = load_trained(a.run_dir, B, a.seed)
        probe = Probe(pol, rule)
        cols = {"success": [], "adv_success": [], "adv_goal_dist": [], "goal_dist": []}
        with torch.no_grad():
            for _ in range(max(1, a.episodes // B)):
                r = run_round(pol.env, probe, torch.full((B,), n, dtype=torch.long), explore=False)
                for k in cols:
                    cols[k].append(r[k].float())
        rows[rule] = {k: torch.cat(v).mean().item() for k, v in cols.items()}
        x = rows[rule]
        print(f"{rule:12s} ADV {100 * x['adv_success']:5.1f}%  adv->goal {x['adv_goal_dist']:5.1f} m   "
              f"AG {100 * x['success']:5.1f}%  coop->goal {x['goal_dist']:5.1f} m", flush=True)
    if a.out:
        a.out.write_text(json.dumps({"run_dir": str(a.run_dir), "episodes": a.episodes, "seed": a.seed, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
