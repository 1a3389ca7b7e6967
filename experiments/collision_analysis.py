"""Where a trained policy's real contacts happen (issue 11, part 2: why the local network collides).

    python experiments/collision_analysis.py <run_dir> [episodes=500] [seed=12345]

Flies the run's greedy policies (as `evaluate` does) and, per step and per cooperator, reads the world's contact
flags (`World.collision_uav` / `collision_obstacle`) beside the cooperator's `arrived` flag. Prints one JSON line:
contact steps per episode, the share of them with the UAV inside its target's arrival radius (eq. 20 then pays
r_arr + r_col = +30 − 20 = +10 per step: arriving while in contact still pays), by kind, and by episode third.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch
from tensordict import TensorDict

from smaddpg_trl.policy import Policy


def analyse(run_dir: Path, episodes: int = 500, seed: int = 12345, num_envs: int = 250) -> dict:
    B = min(num_envs, episodes)
    policy, n, _ = Policy.load(run_dir, B, seed)
    env = policy.env
    sl = env.group_slice["agents"]
    S = env.cfg.max_steps
    tot = {k: 0.0 for k in ("contact", "contact_arrived", "uav", "uav_arrived", "obstacle", "obstacle_arrived",
                            "agent_steps", "arrived_steps")}
    thirds = torch.zeros(3)
    rounds = -(-episodes // B)
    with torch.no_grad():
        for _ in range(rounds):
            td = env.reset(TensorDict({"n_agents": torch.full((B,), n)}, batch_size=[B]))
            targets: dict = {}
            for t in range(S):
                td, targets, _ = policy.act(td, t, targets, False)
                td = env.step(td).get("next")
                w = env.world
                act = td.get(("agents", "mask")).T.float()  # [n, B]
                arr = td.get(("agents", "arrived")).T.float() * act
                cu, co = w.collision_uav[sl] * act, w.collision_obstacle[sl] * act
                c = ((cu + co) > 0).float()
                tot["contact"] += c.sum().item()
                tot["contact_arrived"] += (c * arr).sum().item()
                tot["uav"] += cu.sum().item()
                tot["uav_arrived"] += (cu * arr).sum().item()
                tot["obstacle"] += co.sum().item()
                tot["obstacle_arrived"] += (co * arr).sum().item()
                tot["agent_steps"] += act.sum().item()
                tot["arrived_steps"] += arr.sum().item()
                thirds[min(3 * t // S, 2)] += c.sum().item()
    E = rounds * B
    out = {"run_dir": str(run_dir), "episodes": E, "n_agents": n,
           "contact_steps_per_episode": tot["contact"] / E,
           "share_of_contacts_while_arrived": tot["contact_arrived"] / max(tot["contact"], 1),
           "share_of_time_arrived": tot["arrived_steps"] / max(tot["agent_steps"], 1),
           "uav_contact_steps_per_episode": tot["uav"] / E,
           "uav_contacts_while_arrived": tot["uav_arrived"] / max(tot["uav"], 1),
           "obstacle_contact_steps_per_episode": tot["obstacle"] / E,
           "obstacle_contacts_while_arrived": tot["obstacle_arrived"] / max(tot["obstacle"], 1),
           "contacts_by_episode_third": (thirds / thirds.sum().clamp_min(1)).tolist()}
    return out


if __name__ == "__main__":
    args = dict(a.split("=", 1) for a in sys.argv[2:])
    print(json.dumps(analyse(Path(sys.argv[1]), int(args.get("episodes", 500)), int(args.get("seed", 12345)))))
