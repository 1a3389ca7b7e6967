"""Can SMADDPG's global network (`PointerSeq2Seq`, the inputs `SMADDPG.choose_targets` gives it) represent
a near-optimal one-to-one assignment at all? A supervised probe, not a learner: it fits the pointer network
to the Hungarian optimum's labels on fresh planning layouts by eq. 10's likelihood, then reads its greedy
assignment's total distance over the optimum on 1000 other layouts (the `evaluate` ratio). If the probe
reaches <= 1.10 the architecture and inputs can express the rule and what limits the trained run is the
learning signal; if it cannot, the network is the limit.

    python experiments/probe_assignment.py [--n 6] [--layouts 20000] [--steps 3000]
"""

from __future__ import annotations

import argparse

import torch
from scipy.optimize import linear_sum_assignment

from smaddpg_trl.assignment import decision_layout, greedy_nearest, ratio
from smaddpg_trl.bench import _train_cfg
from smaddpg_trl.policy import build_sides, make_run_env, seed_everything


def layouts(algo, env, n: int, count: int):
    """``count`` fresh start states: the global network's inputs and the Hungarian labels."""
    out, B = [], env.batch_size[0]
    for _ in range((count + B - 1) // B):
        td = env.reset()
        uav, um, lm, lmm = decision_layout(td)
        cost = torch.cdist(uav.double(), lm.double()).numpy()
        lab = torch.zeros(um.shape, dtype=torch.long)
        for b in range(B):
            r, k = linear_sum_assignment(cost[b][:n, :n])
            lab[b, r] = torch.from_numpy(k)
        out.append((*algo._inputs(td), lab, (uav, um, lm, lmm)))
    cat = [torch.cat([o[i] for o in out])[:count] for i in range(5)]
    lay = tuple(torch.cat([o[5][i] for o in out])[:count] for i in range(4))
    return cat, lay


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=6)
    p.add_argument("--layouts", type=int, default=20000)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--hidden", type=int, default=64)
    a = p.parse_args()
    torch.set_num_threads(1)
    seed_everything(0)
    cfg = _train_cfg(["scenario=planning", f"scenario.n_agents={a.n}", f"algo.global_hidden={a.hidden}"])
    env = make_run_env(cfg, 250, capacity=a.n)
    algos, _, _ = build_sides(cfg, env, total_steps=1)
    sm = algos["algo"]
    (obs, mask, lm, lmm, lab), _ = layouts(sm, env, a.n, a.layouts)
    (tobs, tmask, tlm, tlmm, _), tlay = layouts(sm, env, a.n, 1000)
    net, opt = sm.global_net, sm.opt_global
    g = torch.Generator().manual_seed(0)
    for step in range(a.steps + 1):
        i = torch.randint(0, len(obs), (256,), generator=g)
        loss = net.nll(obs[i], mask[i], lm[i], lmm[i], lab[i])
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % 500 == 0:
            with torch.no_grad():
                greedy, _ = net.act(tobs, tmask, tlm, tlmm, greedy=True)
                r = ratio(*tlay, greedy)
            print(f"step {step:5d}  nll {loss.item():.3f}  greedy ratio {r.mean():.3f} (median {r.median():.3f}, "
                  f"optimal {(r < 1 + 1e-6).float().mean():.2f})", flush=True)
    print(f"nearest-free {ratio(*tlay, greedy_nearest(*tlay)).mean():.3f}")




def bandit(argv: list[str] | None = None) -> None:
    """The same global-network training as a run's (`SMADDPG.end_round` on rounds of 64 envs, 8 start states
    x 8 sampled assignments), but each slot's return replaced by minus its UAV's distance to the target it was
    given (+ Gaussian noise): what a converged flight controller's return carries, without flying. Shows what
    the elite memory and eq. 10 make of a clean per-slot signal in a run's number of rounds.

        python experiments/probe_assignment.py bandit [--rounds 250] [--noise 0] [algo.key=value ...]
    """
    import sys

    from smaddpg_trl.algos import RoundInfo

    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=250)
    p.add_argument("--noise", type=float, default=0.0, help="std of the noise on each slot's return, in metres")
    p.add_argument("--n", type=int, default=6)
    a, over = p.parse_known_args(argv if argv is not None else sys.argv[2:])
    torch.set_num_threads(1)
    seed_everything(0)
    cfg = _train_cfg(["scenario=planning", f"scenario.n_agents={a.n}", *over])
    env = make_run_env(cfg, 64, capacity=a.n)
    algos, _, _ = build_sides(cfg, env, total_steps=1)
    sm = algos["algo"]
    K = sm.start_group
    eval_env = make_run_env(cfg, 250, capacity=a.n)
    (tobs, tmask, tlm, tlmm, _), tlay = layouts(sm, eval_env, a.n, 1000)
    for r in range(a.rounds + 1):
        env.reset()
        td = env.copy_start((torch.arange(64) // K) * K)
        targets = sm.choose_targets(td, explore=True)
        uav, um, lm, _ = decision_layout(td)
        goal = torch.gather(lm, 1, targets.unsqueeze(-1).expand(*targets.shape, 3))
        d = (uav - goal).norm(dim=-1)
        sig = (-d + a.noise * torch.randn_like(d)) * um
        sm.end_round(RoundInfo(decision=td, targets=targets, returns=sig.sum(-1), n_agents=um.sum(-1),
                               slot_task=sig, slot_flight=sig))
        if r % 50 == 0:
            with torch.no_grad():
                greedy, _ = sm.global_net.act(tobs, tmask, tlm, tlmm, greedy=True)
            print(f"round {r:4d}  greedy ratio {ratio(*tlay, greedy).mean():.3f}", flush=True)


if __name__ == "__main__" and len(__import__("sys").argv) > 1 and __import__("sys").argv[1] == "bandit":
    bandit()
elif __name__ == "__main__":
    main()
