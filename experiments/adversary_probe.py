"""What could an adversary score against a trained run's cooperators? (issue 9: "a baseline that loses badly
is a bug until shown otherwise").

    python experiments/adversary_probe.py <run_dir> [--episodes 1000] [--seed 12345]
    python experiments/adversary_probe.py <run_dir> --clone closest [--attend]   # can its network express it?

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
from scripted_deception import fly  # experiments/: the same straight flight as the scripted-policy table

from smaddpg_trl.evaluate import load_trained


def pick(rule: str, td, state: dict) -> torch.Tensor:
    """The point [B, 1, 3] the scripted adversary flies to this step."""
    lm = td["landmarks", "position"]  # [B, L, 3]
    has_mask = ("landmarks", "mask") in td.keys(True)
    lmask = td["landmarks", "mask"].bool() if has_mask else torch.ones(lm.shape[:2], dtype=torch.bool)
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
            cmd = fly(pa, pick(self.rule, td, self.state))
            td.set(("adversary", "action"), cmd.to(td["adversary", "action"].dtype))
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
    ap.add_argument("--clone", default="", help="behaviour-clone this rule into a fresh adversary actor instead")
    ap.add_argument("--attend", action="store_true", help="the clone's set network with the attention readout")
    a = ap.parse_args()
    if a.clone:
        x = clone(a.run_dir, a.clone, attend=a.attend)
        print(f"clone of {a.clone} (attend={a.attend}): ADV {100 * x['adv_success']:5.1f}%  adv->goal "
              f"{x['adv_goal_dist']:5.1f} m  fit MSE {x['mse']:.4f}")
        return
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
        record = {"run_dir": str(a.run_dir), "episodes": a.episodes, "seed": a.seed, "rows": rows}
        a.out.write_text(json.dumps(record, indent=1))



def clone(run_dir: Path, rule: str = "closest", episodes: int = 2000, steps: int = 3000, attend: bool = False,
          seed: int = 12345) -> dict:
    """Behaviour cloning: can the adversary's own actor network (a fresh `SetNet` actor of the run's shape)
    represent ``rule``? Collects the adversary's observations and the rule's actions against the run's trained
    cooperators, fits the actor by MSE (Adam 1e-3, minibatch 1024), then flies the clone greedily on fresh
    episodes. A clone that reaches the rule's success says the network can express the policy and the RL
    signal is what DDPG misses."""
    from smaddpg_trl.loop import run_round
    from smaddpg_trl.modules.local import make_actor

    B = 250
    pol, n, _ = load_trained(run_dir, B, seed + 1)
    keys = [("adversary", "observation"), ("adversary", "uav_set"), ("adversary", "landmark_set")]
    data = {k: [] for k in keys}
    acts = []

    class Record(Probe):
        def act(self, td, t, targets, explore):
            td, targets, decided = super().act(td, t, targets, explore)
            for k in keys:
                data[k].append(td[k].clone())
            acts.append(td["adversary", "action"].clone())
            return td, targets, decided

    rec = Record(pol, rule)
    with torch.no_grad():
        for _ in range(episodes // B):
            run_round(pol.env, rec, torch.full((B,), n, dtype=torch.long), explore=False)
    X = {k: torch.cat(v) for k, v in data.items()}
    Y = torch.cat(acts)
    spec = next(g for g in pol.env.groups if g.name == "adversary")
    actor = make_actor(X[keys[0]].shape[-1], 1, group="adversary", sets=spec.sets, relate=spec.relate, attend=attend)
    opt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    from tensordict import TensorDict

    N = Y.shape[0]
    g = torch.Generator().manual_seed(0)
    for _ in range(steps):
        idx = torch.randint(0, N, (1024,), generator=g)
        td = TensorDict({k: X[k][idx] for k in keys}, batch_size=[1024])
        loss = (actor(td)["adversary", "action"] - Y[idx]).square().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    pol2, n, _ = load_trained(run_dir, B, seed)  # the clone flies in the trained adversary's place
    next(iter(pol2.algos["adversary_algo"].learners.values())).actor.load_state_dict(actor.state_dict())
    cols = {"adv_success": [], "adv_goal_dist": []}
    with torch.no_grad():
        for _ in range(1000 // B):
            r = run_round(pol2.env, pol2, torch.full((B,), n, dtype=torch.long), explore=False)
            for k in cols:
                cols[k].append(r[k].float())
    out = {k: torch.cat(v).mean().item() for k, v in cols.items()}
    out["mse"] = loss.item()
    return out


if __name__ == "__main__":
    main()
