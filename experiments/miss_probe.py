"""Where do a communication run's missed listeners end up, and what was near them? (issue 11, session 22)

    python experiments/miss_probe.py <run_dir> [--episodes 1000] [--seed 12345]

Flies the run's greedy policies on ``--episodes`` fresh envs (one batch; not `evaluate`'s 250-env rounds, so its
episodes are not eval.json's) and prints, for the listeners outside the arrival radius at the last step (missed)
against every listener: how far they started, whether they had been inside earlier, their distance 10 and 5 steps
before the end, whether a partner on the same landmark is inside, their nearest other listener, their closest gap
to an obstacle over the last 10 steps, speed, and the vertical / horizontal parts of the miss. Session 22 read from
it that `flight=collision_free`'s extra misses are listeners that had arrived and either moved out of the way of an
obstacle passing the landmark or were held apart from the partner on their landmark, and did not fly back."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from tensordict import TensorDict

from smaddpg_trl.evaluate import load_trained


def med(x: torch.Tensor) -> float:
    return float(x.median()) if x.numel() else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=12345)
    a = ap.parse_args()
    B = a.episodes
    pol, n, _ = load_trained(a.run_dir, B, a.seed)
    env, cfg = pol.env, pol.env.cfg
    td = env.reset(TensorDict({"n_agents": torch.full((B,), n)}, batch_size=[B]))
    goal = env.state["goal"].T.long()  # [B, n] each listener's landmark

    def to_goal(td):  # [B, n] distance of each listener to its landmark, and the landmarks' positions [B, n, 3]
        tgt = torch.gather(td["landmarks", "position"], 1, goal.unsqueeze(-1).expand(-1, -1, 3))
        return (td["agents", "position"] - tgt).norm(dim=-1), tgt

    def obstacle_gap(td):  # [B, n] surface gap to the nearest obstacle
        p, o = td["agents", "position"], td["obstacles", "position"]
        return (p.unsqueeze(2) - o.unsqueeze(1)).norm(dim=-1).min(-1).values - cfg.r_uav - cfg.r_adv

    d0, _ = to_goal(td)
    dist, gaps, targets = [], [], {}
    with torch.no_grad():
        for t in range(cfg.max_steps):
            td, targets, _ = pol.act(td, t, targets, False)
            td = env.step(td)["next"]
            dist.append(to_goal(td)[0])
            gaps.append(obstacle_gap(td))
    D, G = torch.stack(dist), torch.stack(gaps)  # [T, B, n]
    dT, tgt = to_goal(td)
    r = cfg.d_aim
    miss = dT > r
    print(f"{a.run_dir}: listeners {miss.numel()}, missed at the last step {int(miss.sum())} "
          f"({100 * miss.float().mean():.2f}%)")
    if not miss.any():
        return
    same = goal.unsqueeze(-1) == goal.unsqueeze(-2)
    eye = torch.eye(n, dtype=torch.bool)
    partner_in = ((same & ~eye) & (dT <= r).unsqueeze(-2)).any(-1)
    p, v = td["agents", "position"], td["agents", "velocity"]
    near = ((p.unsqueeze(2) - p.unsqueeze(1)).norm(dim=-1) + 1e9 * eye).min(-1).values
    last_gap = G[-10:].min(0).values
    u = (tgt - p) / dT.clamp_min(1e-6).unsqueeze(-1)
    rows = [
        ("start distance to the landmark (m)", d0),
        ("inside the radius at some earlier step (share)", (D[:-1] <= r).any(0).float()),
        ("distance 10 steps before the end (m)", D[-11]),
        ("distance 5 steps before the end (m)", D[-6]),
        ("a partner on the same landmark inside (share)", partner_in.float()),
        ("nearest other listener (m)", near),
        ("closest obstacle gap over the last 10 steps (m)", last_gap),
        ("... within 20 m of an obstacle then (share)", (last_gap < 20).float()),
        ("speed at the end (m/s)", v.norm(dim=-1)),
        ("radial speed toward the landmark (m/s)", (v * u).sum(-1)),
        ("vertical offset from the landmark (m)", (p - tgt)[..., 2].abs()),
        ("horizontal offset from the landmark (m)", (p - tgt)[..., :2].norm(dim=-1)),
    ]
    print(f"{'median (shares: mean)':50s} {'missed':>8s} {'arrived':>8s}")
    for name, x in rows:
        f = (lambda y: float(y.mean())) if "share" in name else med
        print(f"{name:50s} {f(x[miss]):8.2f} {f(x[~miss]):8.2f}")


if __name__ == "__main__":
    main()
