"""``python -m smaddpg_trl.evaluate run_dir=<dir> [episodes=1000] [n_agents=K] [adversary=<run_dir>] [seed=S]``

Runs a trained run's greedy policies on fresh episodes; prints one JSON object, also written to ``<run_dir>/eval.json``
(or ``out=<name>.json``): each per-episode metric (`metrics.eval_columns`) with its 95% interval; with one-to-one
targets, the assignment's total distance over the Hungarian optimum (``assign_ratio``; also ``nearest_ratio``,
``random_ratio``) and the path flown until arrival (``path_length``, m) over its straight-line bound (``path_ratio``);
where the task defines the right pick, its rate (``assign_acc``, ``adv_assign_acc``). ``adversary=<run_dir>``:
cross-play against another run's adversary. These need ``out=<name>.json``: ``safety_filter=rvo`` (the cooperators'
commands through `SafetyFilter`; cost: ``filter_ms_per_step``), ``world=n_obstacles=8,moving_targets=true`` (a harder
world), ``assign=index|random|nearest|hungarian|oracle`` (`ASSIGN`: who picks the targets the controllers fly) and
``actor=latest`` (each DDPG/MADDPG learner's latest actor, not the ``algo.policy_ema`` average the run acts with).

``python -m smaddpg_trl.evaluate policy=scripted scenario=<name> [n_agents=6] [avoid=rvo|repulse] [world=...]
out=<path>.json``: the classical `ScriptedPolicy`, same loop and metrics, with its decision time ``ms_per_step``."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from .cli import UserError, parse_kv, parse_world, require, run_cli
from .metrics import eval_columns
from .stats import ci95

SPEC = {"run_dir": (str, None), "episodes": (int, 1000), "n_agents": (int, 0), "adversary": (str, ""),
        "seed": (int, 12345), "num_envs": (int, 250), "checkpoint": (str, "last"), "device": (str, "cpu"),
        "out": (str, "eval.json"), "policy": (str, "trained"), "scenario": (str, ""), "avoid": (str, "rvo"),
        "world": (str, ""), "safety_filter": (str, "none"), "assign": (str, "learned"), "actor": (str, "average"),
        "rvo_margin": (float, None), "rvo_horizon": (float, None)}  # None: `ScriptedPolicy`'s (1 m, 10 s)


ASSIGN = {"learned": "the run's global network (greedy in every rotation of the agent order, the best-scored kept)",
          "index": "the run's global network decoded greedily in the agents' index order only (Alg. 1's one sequence)",
          "random": "a uniformly random assignment (one-to-one where the task's targets are)",
          "nearest": "each UAV in index order takes its nearest free target (its nearest target where they may repeat)",
          "hungarian": "the assignment of least total distance (one-to-one targets)",
          "oracle": "the task's right targets (communication: each listener's goal, read from the speaker's slots)"}
"""``assign=``: who picks the targets the trained flight controllers fly to (ablations of the global network)."""


def set_assignment(policy, method: str, seed: int) -> None:
    """Replace the ``algo`` side's global network by ``method`` (`ASSIGN`) in ``policy``, its flight unchanged."""
    import torch

    from . import assignment as asg

    side, sc = policy.algos["algo"], policy.env.scenario
    if method == "learned":
        return
    g = side.target_group
    require(g is not None, f"assign={method} needs a run whose algo assigns targets (smaddpg), this one is {side.name}")
    require(method != "hungarian" or sc.unique_targets,
            f"assign=hungarian needs one-to-one targets; {sc.name}'s may repeat (try assign=oracle)")
    require(method != "oracle" or sc.true_targets(policy.env.fake_tensordict(), g) is not None,
            f"assign=oracle needs a task that defines the right targets; {sc.name}'s {g} have none")
    gen = torch.Generator().manual_seed(seed + 1)  # apart from `measure`'s random_ratio draws

    def choose(td, explore: bool) -> torch.Tensor:
        if method == "index":
            return side.global_net.act(*side._inputs(td), greedy=True)[0]
        uav, mask, lm, lm_mask = asg.decision_layout(td, g)
        if method == "oracle":
            return sc.true_targets(td, g)
        if method == "hungarian":
            return asg.hungarian(uav, mask, lm, lm_mask)[0]
        if method == "nearest" and sc.unique_targets:
            return asg.greedy_nearest(uav, mask, lm, lm_mask)
        if method == "nearest":  # targets may repeat: each UAV's nearest active one
            return torch.cdist(uav, lm).masked_fill(~lm_mask.unsqueeze(1), float("inf")).argmin(-1)
        if sc.unique_targets:
            return asg.random_assignment(mask, lm_mask, gen).to(uav.device)
        return torch.multinomial(lm_mask.cpu().float(), mask.shape[1], replacement=True, generator=gen).to(uav.device)

    side.choose_targets = choose


def measure(ev, n: int, episodes: int, B: int, seed: int) -> dict:
    """Mean and 95% interval of every per-episode metric over ``ceil(episodes / B)`` rounds of ``ev.rollout``."""
    import torch

    cols: dict[str, list] = {}
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for _ in range(math.ceil(episodes / B)):
            r = ev.rollout(torch.full((B,), n, dtype=torch.long))
            got = {k: r[k].cpu() for k in eval_columns(ev.env.scenario.info_keys) if k in r}
            for k, v in {**got, **assignment_columns(ev, r, gen)}.items():
                cols.setdefault(k, []).append(v)
    out = {}
    for k, v in cols.items():
        x = torch.cat(v)
        out[k], out[f"{k}_ci95"] = x.double().mean().item(), ci95(x)
    return out


def use_latest_actor(policy) -> None:
    """Greedy acting with every learner's latest actor, not its ``policy_ema`` parameter average (``actor=latest``)."""
    for side in policy.algos.values():
        for lr in side.learners.values():
            lr.ema = None


def evaluate(run_dir: Path, episodes: int = 1000, n_agents: int = 0, adversary: str = "", seed: int = 12345,
             num_envs: int = 250, checkpoint: str = "last", device: str = "cpu", safety_filter: str = "none",
             world: dict | None = None, rvo: dict | None = None, assign: str = "learned", actor: str = "average"):
    """The module's evaluation of ``run_dir``: ``safety_filter="rvo"`` through `SafetyFilter` (``rvo``: its ``margin``,
    ``horizon``), ``world`` overrides, ``assign`` (`ASSIGN`), ``actor="latest"`` (`use_latest_actor`)."""
    from .policy import Policy
    from .scripted import SafetyFilter

    B = max(1, min(num_envs, episodes))
    ev, n, adv_from = Policy.load(run_dir, B, seed, n_agents, adversary, checkpoint, device, world)
    set_assignment(ev, assign, seed)
    if actor == "latest":
        use_latest_actor(ev)
    if safety_filter == "rvo":
        ev = SafetyFilter(ev, **(rvo or {}))
    metrics, cfg = measure(ev, n, episodes, B, seed), ev.cfg
    out = {"run_dir": str(run_dir), "scenario": cfg.scenario.name, "algo": cfg.algo.name, "n_agents": n,
           "episodes": math.ceil(episodes / B) * B, "seed": seed}
    for key, value, default in (("world", dict(world or {}), {}), ("assign", assign, "learned"),
                                ("actor", actor, "average")):
        if value != default:
            out[key] = value
    if "adversary_algo" in ev.algos:
        out["adversary"] = adv_from or f"{cfg.adversary_algo.name} (own run)"
    if safety_filter != "none":
        out["safety_filter"] = safety_filter
        out.update({f"rvo_{k}": v for k, v in (rvo or {}).items()})
        out["filter_ms_per_step"] = 1000 * ev.seconds / max(ev.calls, 1)
    return {**out, **metrics}


class ScriptedRunner:
    """`ScriptedPolicy` as `loop.run_round` drives a policy (no learners), timed."""

    algos: dict = {}
    target_groups: set = set()

    def __init__(self, scripted):
        self.scripted, self.env, self.seconds, self.calls = scripted, scripted.env, 0.0, 0

    def act(self, td, t: int, targets, explore: bool):
        t0 = time.perf_counter()
        td = self.scripted(td)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return td, targets or {}, []

    def rollout(self, n_agents):
        from .loop import run_round

        return run_round(self.env, self, n_agents, explore=False)


def evaluate_scripted(scenario: str, episodes: int = 1000, n_agents: int = 6, avoid: str = "rvo", seed: int = 12345,
                      num_envs: int = 250, device: str = "cpu", world: dict | None = None, rvo: dict | None = None):
    """``policy=scripted`` (the module's): `ScriptedPolicy` flying ``avoid`` in the scenario's world + ``world``."""
    from .envs import make_env
    from .policy import seed_everything
    from .scripted import ScriptedPolicy

    B = max(1, min(num_envs, episodes))
    seed_everything(seed)
    env = make_env(scenario, num_envs=B, n_agents=n_agents, max_agents=n_agents, seed=seed, device=device,
                   **(world or {}))
    runner = ScriptedRunner(ScriptedPolicy(env, avoid=avoid, **(rvo or {})))
    metrics = measure(runner, n_agents, episodes, B, seed)
    return {"policy": f"scripted (Hungarian + {avoid})", "scenario": scenario, "n_agents": n_agents,
            **{f"rvo_{k}": v for k, v in (rvo or {}).items()}, "world": dict(world or {}),
            "episodes": math.ceil(episodes / B) * B, "seed": seed, "num_envs": B,
            "ms_per_step": 1000 * runner.seconds / max(runner.calls, 1), **metrics}


def assignment_columns(ev, r: dict, gen) -> dict:
    """A round's per-episode assignment columns (the module's ``*_ratio``, ``assign_acc``, ``adv_assign_acc``)."""
    from . import assignment as asg

    out, sc, first = {}, ev.env.scenario, r["decisions"].get("algo")
    if sc.unique_targets:
        layout = asg.decision_layout(first if first is not None else r["start"], sc.lead)
        opt = asg.hungarian(*layout)[1]
        if first is not None and (sc.lead, "target") in first.keys(True):
            targets = first.get((sc.lead, "target"))
            out["assign_ratio"] = asg.ratio(*layout, targets, optimum=opt)
            # the flown path over its bound: the straight line from the assign step to the arrival radius
            bound = asg.straight_line(*layout, targets, ev.env.cfg.d_aim)
            out["path_ratio"] = r["path_length"].cpu().double() / bound.clamp_min(1e-9)
        out["nearest_ratio"] = asg.ratio(*layout, asg.greedy_nearest(*layout), optimum=opt)
        out["random_ratio"] = asg.ratio(*layout, asg.random_assignment(layout[1], layout[3], gen), optimum=opt)
    for side, key in (("algo", "assign_acc"), ("adversary_algo", "adv_assign_acc")):
        if (d := r["decisions"].get(side)) is None:
            continue
        g = ev.algos[side].target_group
        if (truth := sc.true_targets(d, g)) is not None:
            m = d.get((g, "mask")).float()
            out[key] = (((d.get((g, "target")) == truth).float() * m).sum(-1) / m.sum(-1).clamp_min(1)).cpu()
    return out


def save(out: dict, path: Path) -> None:
    """Write an `evaluate` result as ``eval.json``."""
    path.write_text(json.dumps(out, indent=2) + "\n")


def main(argv: list[str]) -> int:
    a = parse_kv(argv, SPEC)
    require(a["policy"] in ("trained", "scripted"), "policy must be 'trained' (a run_dir's networks) or 'scripted' "
            f"(the classical baseline), got {a['policy']!r}")
    require(a["episodes"] >= 1, f"episodes must be >= 1, got {a['episodes']}")
    rvo = {k: a[f"rvo_{k}"] for k in ("margin", "horizon") if a[f"rvo_{k}"] is not None}  # the others: the defaults
    require(not rvo.get("margin", 0.0) < 0, f"rvo_margin must be >= 0 (metres), got {rvo.get('margin')}")
    require(not rvo.get("horizon", 1.0) <= 0, f"rvo_horizon must be > 0 (seconds), got {rvo.get('horizon')}")
    out, path = (main_scripted if a["policy"] == "scripted" else main_trained)(a, rvo, parse_world(a["world"]))
    path.parent.mkdir(parents=True, exist_ok=True)
    save(out, path)
    print(json.dumps(out))
    return 0


def main_trained(a: dict, rvo: dict, world: dict) -> tuple[dict, Path]:
    require(bool(a["run_dir"]), "run_dir=<a training run directory> is required")
    run_dir = Path(a["run_dir"])
    require(run_dir.is_dir(), f"run_dir {a['run_dir']!r} is not a directory")
    require(a["checkpoint"] in ("last", "best"), f"checkpoint must be 'last' or 'best', got {a['checkpoint']!r}")
    require("/" not in a["out"] and a["out"].endswith(".json"),
            f"out must be a file name ending in .json (written into run_dir), got {a['out']!r}")
    require(a["safety_filter"] in ("none", "rvo"), f"safety_filter must be 'none' or 'rvo', got {a['safety_filter']!r}")
    require(not rvo or a["safety_filter"] != "none",
            "rvo_margin= / rvo_horizon= tune the RVO filter: they need safety_filter=rvo")
    require(a["assign"] in ASSIGN, f"assign must be one of {', '.join(ASSIGN)}, got {a['assign']!r}")
    require(a["actor"] in ("average", "latest"), f"actor must be 'average' or 'latest', got {a['actor']!r}")
    # an evaluation other than the run's own goes to its own file: eval.json keeps the run's result
    for on, option, kept in ((a["safety_filter"] != "none", "safety_filter=rvo",
                              "the policy alone's result stays there; the filtered one is reported apart"),
                             (bool(world), "world=", "the run's own world's result stays there"),
                             (a["assign"] != "learned", "assign=", "the learned assignment's result stays there"),
                             (a["actor"] != "average", "actor=latest", "the run's own acting result stays there")):
        require(not on or a["out"] != "eval.json", f"{option} needs out=<name>.json other than eval.json ({kept})")
    require(not (run_dir / a["out"]).exists(), f"out {a['out']!r} exists already in run_dir: choose another name, "
            f"e.g. out=eval_{a['seed']}.json (nothing is overwritten)")
    return evaluate(run_dir, a["episodes"], a["n_agents"], a["adversary"], a["seed"], a["num_envs"], a["checkpoint"],
                    a["device"], a["safety_filter"], world, rvo, a["assign"], a["actor"]), run_dir / a["out"]


def main_scripted(a: dict, rvo: dict, world: dict) -> tuple[dict, Path]:
    from .envs.scenarios import SCENARIOS
    from .scripted import ScriptedPolicy

    require(a["scenario"] in SCENARIOS,
            f"policy=scripted needs scenario= one of {sorted(SCENARIOS)}, got {a['scenario']!r}")
    avoid = list(ScriptedPolicy.AVOID)
    require(a["avoid"] in avoid, f"avoid must be one of {avoid}, got {a['avoid']!r}")
    n = a["n_agents"] or 6
    require(n >= 1, f"n_agents must be >= 1, got {a['n_agents']}")
    require(not (a["run_dir"] or a["adversary"]),
            "policy=scripted takes no run_dir= or adversary= (it has no trained networks)")
    require(a["out"] != "eval.json" and a["out"].endswith(".json"),
            f"policy=scripted needs out=<path>.json (where to write the result), got {a['out']!r}")
    path = Path(a["out"])
    require(not path.exists(), f"out {a['out']!r} exists already: choose another name (nothing is overwritten)")
    require(not rvo or a["avoid"] == "rvo", "rvo_margin= / rvo_horizon= tune avoid=rvo, not avoid=" + a["avoid"])
    try:
        return evaluate_scripted(a["scenario"], a["episodes"], n, a["avoid"], a["seed"], a["num_envs"], a["device"],
                                 world, rvo), path
    except (ValueError, TypeError) as e:  # make_env names the bad world key or value
        raise UserError(f"world: {e}") from None


if __name__ == "__main__":
    run_cli(main)
