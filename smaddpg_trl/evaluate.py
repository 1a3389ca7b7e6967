"""``python -m smaddpg_trl.evaluate run_dir=<dir> [episodes=1000] [n_agents=K] [adversary=<run_dir>] [seed=S]``

Runs a trained run's deterministic policies (no exploration noise, greedy pointer decoding) on fresh
episodes and prints one JSON object as its last line, also written to ``<run_dir>/eval.json``
(``out=<name>.json`` for another name). Each per-episode metric comes with a 95% confidence interval:
``success``, ``reward``, ``arrived``, ``collisions``, the safety record (`metrics.SAFETY_COLUMNS`) and the
scenario's declared info keys (`InfoKey`: deception's ``adv_success``, the final ``goal_dist`` in metres...);
where targets are one-to-one, the assignment's total distance over the Hungarian optimum (``assign_ratio``,
beside ``nearest_ratio`` and ``random_ratio`` on the same layouts); where the task defines the right pick, its
rate (``assign_acc``, ``adv_assign_acc``).

``adversary=<run_dir>`` pits this run's cooperators against another run's adversary (Table 3's cross-play, of
any algorithm). ``safety_filter=rvo out=<name>.json`` passes the cooperators' commands through the classical
baseline's RVO (`SafetyFilter`), reported apart with its cost (``filter_ms_per_step``).
``world=n_obstacles=8,moving_targets=true out=<name>.json`` evaluates in a harder world than the training one
(observations must keep their sizes).

``python -m smaddpg_trl.evaluate policy=scripted scenario=<name> [n_agents=6] [avoid=rvo|repulse]
[world=...] out=<path>.json`` runs the classical baseline (Hungarian assignment + reciprocal velocity
obstacles, `ScriptedPolicy`) through the same loop and metrics, with its decision time per env step
(``ms_per_step``).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from .cli import UserError, parse_kv, parse_world, run_cli
from .metrics import eval_columns
from .stats import ci95

SPEC = {"run_dir": (str, None), "episodes": (int, 1000), "n_agents": (int, 0), "adversary": (str, ""),
        "seed": (int, 12345), "num_envs": (int, 250), "checkpoint": (str, "last"), "device": (str, "cpu"),
        "out": (str, "eval.json"), "policy": (str, "trained"), "scenario": (str, ""), "avoid": (str, "rvo"),
        "world": (str, ""), "safety_filter": (str, "none"),
        "rvo_margin": (float, None), "rvo_horizon": (float, None)}  # None: `ScriptedPolicy`'s (1 m, 10 s)


def load_trained(run_dir: Path, num_envs: int, seed: int, n_agents: int = 0, adversary: str = "",
                 checkpoint: str = "last", device: str = "cpu", world: dict | None = None):
    """A run's trained `Policy` on fresh envs: (policy, n_agents to evaluate at, adversary description or None)."""
    from .policy import Policy

    return Policy.load(run_dir, num_envs, seed, n_agents, adversary, checkpoint, device, world)


def evaluate(run_dir: Path, episodes: int = 1000, n_agents: int = 0, adversary: str = "", seed: int = 12345,
             num_envs: int = 250, checkpoint: str = "last", device: str = "cpu", safety_filter: str = "none",
             world: dict | None = None, rvo: dict | None = None) -> dict:
    """``safety_filter="rvo"``: the cooperators' commands pass through `SafetyFilter` (reported apart; ``rvo``: its
    ``margin`` / ``horizon``); ``world``: overrides of the run's world (`Policy.load`)."""
    import torch

    B = max(1, min(num_envs, episodes))
    ev, n, adv_from = load_trained(run_dir, B, seed, n_agents, adversary, checkpoint, device, world)
    if safety_filter == "rvo":
        from .scripted import SafetyFilter

        ev = SafetyFilter(ev, **(rvo or {}))
    cfg = ev.cfg
    cols: dict[str, list] = {}
    rounds = math.ceil(episodes / B)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for _ in range(rounds):
            r = ev.rollout(torch.full((B,), n, dtype=torch.long))
            _collect(cols, r, ev.env.scenario)
            for k, v in assignment_columns(ev, r, gen).items():
                cols.setdefault(k, []).append(v)
    out = {"run_dir": str(run_dir), "scenario": cfg.scenario.name, "algo": cfg.algo.name, "n_agents": n,
           "episodes": rounds * B, "seed": seed}
    if world:
        out["world"] = dict(world)
    if "adversary_algo" in ev.algos:
        out["adversary"] = adv_from or f"{cfg.adversary_algo.name} (own run)"
    if safety_filter != "none":
        out["safety_filter"] = safety_filter
        out.update({f"rvo_{k}": v for k, v in (rvo or {}).items()})
        out["filter_ms_per_step"] = 1000 * ev.seconds / max(ev.calls, 1)
    return _summarise(out, cols)


def _collect(cols: dict, r: dict, scenario) -> None:
    for k in eval_columns(scenario.info_keys):
        if k in r:
            cols.setdefault(k, []).append(r[k].cpu())


def _summarise(out: dict, cols: dict) -> dict:
    import torch

    for k, v in cols.items():
        x = torch.cat(v)
        out[k] = x.double().mean().item()
        out[f"{k}_ci95"] = ci95(x)
    return out


class _Scripted:
    """`ScriptedPolicy` behind the interface `loop.run_round` and `assignment_columns` read (its env; no learners,
    no global network), timed."""

    algos: dict = {}
    target_groups: set = set()

    def __init__(self, scripted):
        self.scripted, self.env, self.seconds, self.calls = scripted, scripted.env, 0.0, 0

    def act(self, td, t: int, targets, explore: bool):
        import time

        t0 = time.perf_counter()
        td = self.scripted(td)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return td, targets or {}, []


def evaluate_scripted(scenario: str, episodes: int = 1000, n_agents: int = 6, avoid: str = "rvo", seed: int = 12345,
                      num_envs: int = 250, device: str = "cpu", world: dict | None = None,
                      rvo: dict | None = None) -> dict:
    """The classical baseline (Hungarian assignment + ``avoid`` flight, `ScriptedPolicy`) through the same loop
    and metrics as a trained run, on the scenario's world with ``world`` overrides (`make_env`); ``ms_per_step``:
    its decision time per env step of the batch (host wall clock, the assignment at step 0 included)."""
    import torch

    from .envs import make_env
    from .loop import run_round
    from .policy import seed_everything
    from .scripted import ScriptedPolicy

    B = max(1, min(num_envs, episodes))
    seed_everything(seed)
    env = make_env(scenario, num_envs=B, n_agents=n_agents, max_agents=n_agents, seed=seed, device=device,
                   **(world or {}))
    runner = _Scripted(ScriptedPolicy(env, avoid=avoid, **(rvo or {})))
    cols: dict[str, list] = {}
    rounds = math.ceil(episodes / B)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for _ in range(rounds):
            r = run_round(env, runner, torch.full((B,), n_agents, dtype=torch.long), explore=False)
            _collect(cols, r, env.scenario)
            for k, v in assignment_columns(runner, r, gen).items():  # the layouts' nearest-free / random ratios
                cols.setdefault(k, []).append(v)
    out = {"policy": f"scripted (Hungarian + {avoid})", "scenario": scenario, "n_agents": n_agents,
           **{f"rvo_{k}": v for k, v in (rvo or {}).items()},
           "world": dict(world or {}), "episodes": rounds * B, "seed": seed, "num_envs": B,
           "ms_per_step": 1000 * runner.seconds / max(runner.calls, 1)}
    return _summarise(out, cols)


def assignment_columns(ev, r: dict, gen) -> dict:
    """Per-episode assignment numbers of a round: where targets are one-to-one, the total UAV–target distance
    at the assign step over the Hungarian optimum for the policy's greedy assignment (``assign_ratio``, SMADDPG
    only) and, on the same layouts, for greedy-nearest-free-target and a random permutation; where the scenario
    knows the right landmark, the fraction of right picks (``assign_acc``; ``adv_assign_acc`` for the adversary)."""
    from . import assignment as asg

    out = {}
    sc = ev.env.scenario
    first = r["decisions"].get("algo")
    if sc.unique_targets:
        td = first if first is not None else r["start"]
        layout = asg.decision_layout(td, sc.lead)
        opt = asg.optimal_distance(*layout)
        if first is not None and (sc.lead, "target") in first.keys(True):
            out["assign_ratio"] = asg.ratio(*layout, first.get((sc.lead, "target")), optimum=opt)
        out["nearest_ratio"] = asg.ratio(*layout, asg.greedy_nearest(*layout), optimum=opt)
        out["random_ratio"] = asg.ratio(*layout, asg.random_assignment(layout[1], layout[3], gen), optimum=opt)
    for side, key in (("algo", "assign_acc"), ("adversary_algo", "adv_assign_acc")):
        d = r["decisions"].get(side)
        if d is None:
            continue
        g = ev.algos[side].target_group
        truth = sc.true_targets(d, g)
        if truth is not None:
            m = d.get((g, "mask")).float()
            out[key] = (((d.get((g, "target")) == truth).float() * m).sum(-1) / m.sum(-1).clamp_min(1)).cpu()
    return out


def save(out: dict, path: Path) -> Path:
    """Write an `evaluate` result as ``eval.json`` is read (by `smaddpg_trl.aggregate`, experiments/table.py)."""
    path.write_text(json.dumps(out, indent=2) + "\n")
    return path


def main(argv: list[str]) -> int:
    a = parse_kv(argv, SPEC)
    if a["policy"] == "scripted":
        return main_scripted(a)
    if a["policy"] != "trained":
        raise UserError(f"policy must be 'trained' (a run_dir's networks) or 'scripted' (the classical baseline), "
                        f"got {a['policy']!r}")
    if not a["run_dir"]:
        raise UserError("run_dir=<a training run directory> is required")
    run_dir = Path(a["run_dir"])
    if not run_dir.is_dir():
        raise UserError(f"run_dir {a['run_dir']!r} is not a directory")
    if a["episodes"] < 1:
        raise UserError(f"episodes must be >= 1, got {a['episodes']}")
    if a["checkpoint"] not in ("last", "best"):
        raise UserError(f"checkpoint must be 'last' or 'best', got {a['checkpoint']!r}")
    if "/" in a["out"] or not a["out"].endswith(".json"):
        raise UserError(f"out must be a file name ending in .json (written into run_dir), got {a['out']!r}")
    if a["safety_filter"] not in ("none", "rvo"):
        raise UserError(f"safety_filter must be 'none' or 'rvo', got {a['safety_filter']!r}")
    if a["safety_filter"] != "none" and a["out"] == "eval.json":
        raise UserError("safety_filter=rvo needs out=<name>.json other than eval.json (the policy alone's result "
                        "stays there; the filtered one is reported apart)")
    rvo = rvo_options(a)
    if rvo and a["safety_filter"] == "none":
        raise UserError("rvo_margin= / rvo_horizon= tune the RVO filter: they need safety_filter=rvo")
    world = parse_world(a["world"])
    if world and a["out"] == "eval.json":
        raise UserError("world= needs out=<name>.json other than eval.json (the run's own world's result stays there)")
    out = evaluate(run_dir, a["episodes"], a["n_agents"], a["adversary"], a["seed"], a["num_envs"], a["checkpoint"],
                   a["device"], a["safety_filter"], world, rvo)
    save(out, run_dir / a["out"])
    print(json.dumps(out))
    return 0


def rvo_options(a: dict) -> dict:
    """The RVO's ``margin`` (m, >= 0) and ``horizon`` (s, > 0) the user set (``rvo_margin=``, ``rvo_horizon=``); the
    others stay `ScriptedPolicy`'s (1 m, 10 s)."""
    out = {k: a[f"rvo_{k}"] for k in ("margin", "horizon") if a[f"rvo_{k}"] is not None}
    if out.get("margin", 0.0) < 0:
        raise UserError(f"rvo_margin must be >= 0 (metres), got {out['margin']}")
    if out.get("horizon", 1.0) <= 0:
        raise UserError(f"rvo_horizon must be > 0 (seconds), got {out['horizon']}")
    return out


def main_scripted(a: dict) -> int:
    from .envs.scenarios import SCENARIOS
    from .scripted import ScriptedPolicy

    if a["scenario"] not in SCENARIOS:
        raise UserError(f"policy=scripted needs scenario= one of {sorted(SCENARIOS)}, got {a['scenario']!r}")
    if a["avoid"] not in ScriptedPolicy.AVOID:
        raise UserError(f"avoid must be one of {list(ScriptedPolicy.AVOID)}, got {a['avoid']!r}")
    if a["episodes"] < 1:
        raise UserError(f"episodes must be >= 1, got {a['episodes']}")
    n = a["n_agents"] or 6
    if n < 1:
        raise UserError(f"n_agents must be >= 1, got {a['n_agents']}")
    if a["run_dir"] or a["adversary"]:
        raise UserError("policy=scripted takes no run_dir= or adversary= (it has no trained networks)")
    if a["out"] == "eval.json" or not a["out"].endswith(".json"):
        raise UserError(f"policy=scripted needs out=<path>.json (where to write the result), got {a['out']!r}")
    path = Path(a["out"])
    if path.exists():
        raise UserError(f"out {a['out']!r} exists already: choose another name (nothing is overwritten)")
    rvo = rvo_options(a)
    if rvo and a["avoid"] != "rvo":
        raise UserError("rvo_margin= / rvo_horizon= tune avoid=rvo, not avoid=" + a["avoid"])
    world = parse_world(a["world"])
    try:
        out = evaluate_scripted(a["scenario"], a["episodes"], n, a["avoid"], a["seed"], a["num_envs"], a["device"],
                                world, rvo)
    except (ValueError, TypeError) as e:  # make_env names the bad world key or value
        raise UserError(f"world: {e}") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    save(out, path)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    run_cli(main)
    sys.exit(0)
