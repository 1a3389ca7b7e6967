"""Issue 11 diagnostic: how well can a network of the local actor's size, on the local actor's observation, imitate
the classical baseline's flight (Hungarian targets held, sampled RVO)? Supervised, no reward: DAgger (Ross et al.
2011) — round 0 the expert flies, later rounds the network flies in a share of the envs that halves each iteration
(beta = 0.5, 0.25, ...), and the expert labels every visited state. Then the network flies alone (the expert's
Hungarian targets, its own commands) for 1000 greedy episodes, seed 12345, as `evaluate` measures a policy.

    python experiments/imitate_rvo.py [--hidden 128] [--layers 2] [--norm] [--iters 8] [--steps 3000]
                                      [--margin 1] [--horizon 10] [--prio 1] [--threads 1]

``--prio c`` draws the stored samples where the expert's command differs from straight flight at the target (its
RVO stepped in) c times as often as the others.

Prints per iteration the squared command error's median / 90th / 99th percentile on 100k stored samples and the
last round's success / collision-free rate (the mixed rollout), then the network alone's figures.
"""

from __future__ import annotations

import argparse
import time

import torch
from torch import nn

from smaddpg_trl.envs import make_env
from smaddpg_trl.loop import run_round
from smaddpg_trl.policy import seed_everything
from smaddpg_trl.scripted import ScriptedPolicy, straight_at, unit_ball

WORLD = {"arrival_needs_clearance": True}  # issue 11's training world (it changes no flight, only the reward)


class Imitator:
    """The interface `loop.run_round` drives: the expert labels every step (recorded), the network flies in the
    envs not drawn for the expert (share ``beta``, drawn per env and step)."""

    algos: dict = {}
    target_groups: set = set()

    def __init__(self, env, net, beta: float, record: bool, **rvo):
        self.env, self.net, self.beta, self.record = env, net, beta, record
        self.expert = ScriptedPolicy(env, avoid="rvo", **rvo)
        self.x: list[torch.Tensor] = []
        self.y: list[torch.Tensor] = []
        self.changed: list[torch.Tensor] = []  # the expert's command is not straight flight at the target

    def act(self, td, t, targets, explore):
        obs = td["agents", "observation"].clone()
        td = self.expert(td)  # sets the held Hungarian targets and the expert's command
        label = unit_ball(td["agents", "action"])
        if self.record:
            m = td["agents", "mask"]
            lm, target = td["landmarks", "position"], self.expert.assignment
            goal = torch.gather(lm, 1, target.unsqueeze(-1).expand(*target.shape, 3))
            straight = straight_at(td["agents", "position"], goal)  # the expert's preferred velocity / v_max
            self.x.append(obs[m])
            self.y.append(label[m])
            self.changed.append(((label - straight).norm(dim=-1) > 1e-3)[m])
        if self.beta < 1.0:
            with torch.no_grad():
                own = self.net(obs)
            expert_flies = torch.rand(obs.shape[0], 1, 1) < self.beta
            td["agents", "action"] = torch.where(expert_flies, label, own)
        return td, targets or {}, []


class Standardise(nn.Module):
    def __init__(self, d: int):
        super().__init__()
        self.register_buffer("mu", torch.zeros(d))
        self.register_buffer("sd", torch.ones(d))

    def forward(self, x):
        return (x - self.mu) / self.sd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hidden", type=int, default=128)
    ap.add_argument("--layers", type=int, default=2)
    ap.add_argument("--norm", action="store_true", help="standardise the inputs by round 0's statistics")
    ap.add_argument("--iters", type=int, default=8)
    ap.add_argument("--steps", type=int, default=3000, help="Adam steps (minibatch 1024) per iteration")
    ap.add_argument("--margin", type=float, default=1.0, help="the expert RVO's margin (m)")
    ap.add_argument("--horizon", type=float, default=10.0, help="the expert RVO's horizon (s)")
    ap.add_argument("--prio", type=float, default=1.0, help="draw the samples the expert's RVO changed this often")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    rvo = {"margin": a.margin, "horizon": a.horizon}
    seed_everything(0)
    B = 500
    env = make_env("planning", num_envs=B, n_agents=6, max_agents=6, seed=0, **WORLD)
    d = env.observation_spec["agents", "observation"].shape[-1]
    layers: list[nn.Module] = [Standardise(d), nn.Linear(d, a.hidden), nn.ReLU()]
    for _ in range(a.layers - 1):
        layers += [nn.Linear(a.hidden, a.hidden), nn.ReLU()]
    net = nn.Sequential(*layers, nn.Linear(a.hidden, 3), nn.Tanh())  # the local actor's head (`modules.local`)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    xs: list[torch.Tensor] = []
    ys: list[torch.Tensor] = []
    changed: list[torch.Tensor] = []
    six = torch.full((B,), 6, dtype=torch.long)
    t0 = time.time()
    for it in range(a.iters):
        beta = 1.0 if it == 0 else 0.5**it
        for _ in range(2):
            im = Imitator(env, net, beta, True, **rvo)
            with torch.no_grad():
                out = run_round(env, im, six, explore=False)
            xs += im.x
            ys += im.y
            changed += im.changed
        x, y, ch = torch.cat(xs), torch.cat(ys), torch.cat(changed)
        prob = torch.where(ch, a.prio, 1.0)
        if it == 0 and a.norm:
            net[0].mu.copy_(x.mean(0))
            net[0].sd.copy_(x.std(0).clamp_min(1e-3))
        for _ in range(a.steps):
            i = (torch.randint(0, x.shape[0], (1024,)) if a.prio == 1  # (the uniform rows' draws, as recorded)
                 else torch.multinomial(prob, 1024, replacement=True))
            loss = (net(x[i]) - y[i]).pow(2).sum(-1).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            j = torch.randint(0, x.shape[0], (100_000,))
            e = (net(x[j]) - y[j]).pow(2).sum(-1)
        print(f"iteration {it}: beta {beta:.3f}, {x.shape[0]} samples ({ch.float().mean():.3f} changed), squared "
              f"error p50 {e.median():.4f} "
              f"p90 {e.quantile(0.9):.4f} p99 {e.quantile(0.99):.4f}; last round success "
              f"{out['success'].mean():.3f}, collision-free {out['collision_free'].mean():.3f} "
              f"({time.time() - t0:.0f} s)", flush=True)
    seed_everything(12345)
    ev = make_env("planning", num_envs=250, n_agents=6, max_agents=6, seed=12345, **WORLD)
    keys = ("success", "collision_free", "collisions_uav", "collisions_obstacle", "min_separation")
    res: dict[str, list] = {k: [] for k in keys}
    for _ in range(4):
        with torch.no_grad():
            out = run_round(ev, Imitator(ev, net, 0.0, False, **rvo), torch.full((250,), 6, dtype=torch.long),
                            explore=False)
        for k in keys:
            res[k].append(out[k])
    print("the network alone, 1000 greedy episodes, seed 12345: "
          + ", ".join(f"{k} {torch.cat(v).float().mean():.4f}" for k, v in res.items()), flush=True)


if __name__ == "__main__":
    main()
