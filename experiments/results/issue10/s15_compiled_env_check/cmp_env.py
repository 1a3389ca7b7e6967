"""Compiled vs eager env under a trained policy: (A) evaluation in each, (B) lockstep one-step diffs."""
import sys
from pathlib import Path

import torch

from smaddpg_trl.config import max_agents
from smaddpg_trl.evaluate import _collect, _summarise
from smaddpg_trl.policy import Policy, make_run_env, seed_everything

run = Path(sys.argv[1]); part = sys.argv[2]; B = 250; seed = 12345

def evaluate_on(compiled):
    ev, n, _ = Policy.load(run, B, seed)
    if compiled:
        seed_everything(seed)
        ev.env = make_run_env(ev.cfg, B, capacity=max_agents(ev.cfg), compile=True)
    cols = {}
    with torch.no_grad():
        for _ in range(4):
            r = ev.rollout(torch.full((B,), n, dtype=torch.long))
            _collect(cols, r)
    out = _summarise({}, cols)
    print("compiled" if compiled else "eager", {k: out[k] for k in out if k in ("success", "adv_success", "collisions", "reward")}, flush=True)

def snap(env):
    w = env.world
    s = {("w", k): v.clone() for k, v in vars(w).items() if torch.is_tensor(v)}
    s.update({("e", k): v.clone() for k, v in vars(env).items() if torch.is_tensor(v)})
    s[("state",)] = {k: v.clone() for k, v in env.state.items()}
    return s

def restore(env, s):
    for key, v in s.items():
        if key[0] == "w": setattr(env.world, key[1], v.clone())
        elif key[0] == "e": setattr(env, key[1], v.clone())
        else: env.state = {k: x.clone() for k, x in v.items()}

def lockstep():
    ev, n, _ = Policy.load(run, B, seed)
    env = ev.env
    comp = torch.compile(env._core_step, dynamic=False, options={"cpp_wrapper": True})
    worst = {}
    stats = {}
    hsp_all = []
    orig = env._step_fn
    def step_fn(actions, targets):
        s = snap(env)
        b = comp(actions, targets)
        restore(env, s)
        a = orig(actions, targets)  # eager last: its state carries on
        va, vb = a[("agents","velocity")] if ("agents","velocity") in a else None, None
        vprev = s[("w","v")]  # [3, E, B]
        speed = vprev.norm(dim=0)  # [E, B]
        hs = vprev[:2].norm(dim=0)
        for key in [k for k in a if isinstance(k, tuple) and k[1] == "velocity" and k[0] in ("agents", "adversary")]:
            d = (a[key] - b[key]).norm(dim=-1)  # [B, n]
            bad = d > 1e-3
            stats.setdefault(key, [0, 0])
            stats[key][0] += int(bad.sum()); stats[key][1] += d.numel()
            if bad.any():
                sl = env.group_slice[key[0]]
                hsp = hs[sl].T[bad]
                hsp_all.append(hsp)
        for k in a:
            if torch.is_tensor(a[k]) and a[k].is_floating_point():
                d = (a[k] - b[k]).abs()
                scale = a[k].abs().clamp_min(1.0)
                m = float((d / scale).max())
                worst[k] = max(worst.get(k, 0.0), m)
            elif torch.is_tensor(a[k]):
                neq = int((a[k] != b[k]).sum())
                worst[k] = max(worst.get(k, 0), neq)
        return a
    env._step_fn = step_fn
    with torch.no_grad():
        for _ in range(2):
            ev.rollout(torch.full((B,), n, dtype=torch.long))
    print(stats)
    h = torch.cat(hsp_all) if hsp_all else torch.zeros(0)
    print("horizontal speed before the step of mismatching UAVs: quantiles", h.quantile(torch.tensor([0., .1, .5, .9, 1.])) if len(h) else None, "n", len(h))
    print("heading_eps", env.world.limits.heading_eps if hasattr(env.world, "limits") else None)
    for k, v in sorted(worst.items(), key=lambda kv: -kv[1]):
        print(f"{k}: {v:.3g}")

evaluate_on(part == "compiled") if part in ("eager", "compiled") else lockstep()
