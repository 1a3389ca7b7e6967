"""What deception's and planning's rewards make optimal, with scripted policies (the tables' reading aid).

    python experiments/rewards.py [--episodes 256] [--n-agents 6]

Each side flies straight at a landmark (or hovers), for every pairing of scripted behaviours, under three task
rewards: MPE's distance terms alone (``arrival_reward=False``, ``scenario=deception_mpe``), with eq. 18's arrival term
(the default task reward) and MPE's with the paper's safety terms. Prints each side's mean undiscounted task return
per episode (unscaled) and its success rate, and the floors: how often some cooperator / the adversary starts
inside the goal's arrival radius. Planning: every UAV flies at its nearest target (what a learner without an
assignment is paid for by eq. 20 toward the nearest target, the default) or at its Hungarian target, under both
planning rewards (eq. 20 per UAV, and ``coverage_reward``: ``scenario=planning_spread``), with the mean per-UAV return
and the share of targets covered at the end.
"""

from __future__ import annotations

import argparse

import torch
from tensordict import TensorDict

from smaddpg_trl.envs import make_env
from smaddpg_trl.scripted import ScriptedPolicy, landmark_positions, straight_at


def run(coop: str, adv: str, reward: str, episodes: int, n: int, seed: int = 0):
    env = make_env("deception", num_envs=episodes, n_agents=n, max_agents=n, seed=seed,
                   safety_terms=reward == "safety", arrival_reward=reward == "arrival")
    td = env.reset()
    lm = td["landmarks", "position"]
    pick = lm[torch.arange(episodes), torch.randint(n, (episodes,), generator=torch.Generator().manual_seed(seed))]
    goal = lm[torch.arange(episodes), td["landmarks", "is_goal"].float().argmax(-1)]  # [B, 3]
    cover = landmark_positions(td, ScriptedPolicy(env).assign(td))  # one cooperator per landmark (Hungarian)
    ret_c = torch.zeros(episodes)
    ret_a = torch.zeros(episodes)
    for _ in range(env.cfg.max_steps):
        p, pa = td["agents", "position"], td["adversary", "position"]
        if coop == "goal":
            a = straight_at(p, goal.unsqueeze(1))
        elif coop == "cover":
            a = straight_at(p, cover)
        else:
            a = torch.zeros_like(p)
        if adv == "goal":  # an adversary that knows the goal (an upper bound on what it can learn)
            b = straight_at(pa, goal.unsqueeze(1))
        elif adv == "follow":  # flies where the cooperators' centroid flies
            b = straight_at(pa, p.mean(1, keepdim=True))
        elif adv == "random":  # commits to a random landmark (what an adversary that reads nothing can do)
            b = straight_at(pa, pick.unsqueeze(1))
        elif adv == "middle":  # hedges: the landmarks' centroid
            b = straight_at(pa, lm.mean(1, keepdim=True))
        else:
            b = torch.zeros_like(pa)
        td = env.step(td.update(TensorDict({("agents", "action"): a, ("adversary", "action"): b},
                                           batch_size=[episodes])))["next"]
        ret_c += td["agents", "reward"][:, 0, 0]
        ret_a += td["adversary", "reward"][:, 0, 0]
    return ret_c.mean().item(), td["success"].mean().item(), ret_a.mean().item(), td["adv_success"].mean().item()


def planning(goals: str, coverage: bool, episodes: int, n: int, seed: int = 0):
    env = make_env("planning", num_envs=episodes, n_agents=n, max_agents=n, seed=seed, coverage_reward=coverage)
    td = env.reset()
    if goals == "nearest":  # each UAV's nearest target at reset
        pick = torch.cdist(td["agents", "position"], td["landmarks", "position"]).argmin(-1)
    else:
        pick = ScriptedPolicy(env).assign(td)
    target = landmark_positions(td, pick)
    ret = torch.zeros(episodes)
    for _ in range(env.cfg.max_steps):
        a = straight_at(td["agents", "position"], target)
        td = env.step(td.update(TensorDict({("agents", "action"): a}, batch_size=[episodes])))["next"]
        ret += td["agents", "reward"][:, :, 0].mean(1)
    return ret.mean().item(), td["success"].mean().item()


def floors(n: int, episodes: int = 20000):
    """The chance that some cooperator / the adversary *starts* within the arrival radius of the goal."""
    env = make_env("deception", num_envs=episodes, n_agents=n, max_agents=n, seed=1)
    td = env.reset()
    return td["success"].mean().item(), td["adv_success"].mean().item()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=256)
    ap.add_argument("--n-agents", type=int, default=6)
    a = ap.parse_args()
    for n in sorted({a.n_agents, 12}):
        ag, adv = floors(n)
        print(f"floor at N={n} (20000 resets): a cooperator starts on the goal {100 * ag:.2f}%, "
              f"the adversary {100 * adv:.2f}%")
    print(f"\ndeception N={a.n_agents}, {a.episodes} episodes per row, returns per episode (unscaled)\n")
    print("| task reward | cooperators | adversary | coop return | AG succ | adv return | ADV succ |")
    print("|---|---|---|---:|---:|---:|---:|")
    labels = {"mpe": "MPE, distance only (deception_mpe)", "arrival": "MPE + eq. 18's arrival term (default)",
              "safety": "MPE with safety terms"}
    for reward, label in labels.items():
        for coop in ("goal", "cover", "hover"):
            for adv in ("goal", "follow", "random", "middle", "hover"):
                rc, sc, ra, sa = run(coop, adv, reward, a.episodes, a.n_agents)
                print(f"| {label} | {coop} | {adv} | {rc:.1f} | {100 * sc:.1f}% | {ra:.1f} | {100 * sa:.1f}% |")
    print(f"\nplanning N={a.n_agents}, {a.episodes} episodes per row, mean per-UAV return per episode (unscaled)\n")
    print("| task reward | every UAV flies at | return | targets covered |")
    print("|---|---|---:|---:|")
    for coverage, label in ((False, "eq. 20 per UAV, toward its nearest target (default)"),
                            (True, "coverage_reward (planning_spread)")):
        for goals in ("nearest", "hungarian"):
            r, sc = planning(goals, coverage, a.episodes, a.n_agents)
            print(f"| {label} | its {goals} target | {r:.1f} | {100 * sc:.1f}% |")


if __name__ == "__main__":
    main()
