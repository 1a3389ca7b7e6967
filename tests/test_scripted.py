"""The classical baseline: Hungarian assignment + reciprocal velocity obstacles, batched over envs."""

from __future__ import annotations

import pytest
import torch

from smaddpg_trl.envs import make_env
from smaddpg_trl.scripted import ScriptedPolicy, straight_at, ttc_from_products

from .envs.helpers import place

T = torch.tensor


def test_time_to_collision_by_hand():
    d = T([[10.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    w = T([[2.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    t = ttc_from_products((w * w).sum(-1), (d * w).sum(-1), (d * d).sum(-1) - 4.0**2)  # radius 4 m
    assert t[0].item() == pytest.approx(3.0)  # closes 10 -> 4 m at 2 m/s
    assert t[1].isinf() and t[2].isinf()  # moving away; passing 10 m abreast
    assert t[3].item() == 0.0 and t[4].isinf()  # inside the radius: closing now, or already leaving


def fly_head_on(B: int, avoid: str, **kw) -> tuple[torch.Tensor, torch.Tensor]:
    """Two UAVs in each of B envs sent at each other's side of the arena by `ScriptedPolicy(avoid=..., **kw)` for
    30 steps: the closest gap each env's pair reached [B] and whether both arrived [B, 2]."""
    env = make_env("planning", num_envs=B, n_agents=2, max_agents=2, seed=0, n_obstacles=0)
    td = env.reset()
    lm = T([[[80.0, 0.0, 150.0], [-80.0, 0.0, 150.0]]]).expand(B, 2, 3)
    # the reset's bookkeeping (step 0) with the placed bodies
    td = td.update(place(env, agents=T([[[-60.0, 0.0, 150.0], [60.0, 0.0, 150.0]]]).expand(B, 2, 3), landmarks=lm))
    pol = ScriptedPolicy(env, avoid=avoid, **kw)
    pol(td)
    pol.assignment = T([[0, 1]]).expand(B, 2).clone()  # each flies to the far landmark: head on
    td["step_count"] = torch.ones_like(td["step_count"])  # held: no new assignment at this step
    sep = torch.full((B,), float("inf"))
    for _ in range(30):
        td = env.step(pol(td)).get("next")
        sep = torch.minimum(sep, td["min_separation"].squeeze(-1))
    return sep, td["agents", "arrived"]


@pytest.mark.parametrize("B", [1, 5])
def test_rvo_avoids_a_head_on_pair_that_straight_flight_hits(B):
    """Two UAVs sent at each other's side of the arena: straight flight meets head on; RVO passes by."""
    rvo, arrived = fly_head_on(B, "rvo")
    assert arrived.all()  # RVO still gets both to their targets
    straight, _ = fly_head_on(B, "repulse", repulse=1e-6)  # repulse ~0: straight at the target
    assert (straight <= 0).all()  # the straight pair touches
    assert (rvo > 0).all()  # the avoiding pair never does


def test_a_wider_rvo_margin_passes_the_head_on_pair_further_apart():
    """``margin`` (`evaluate ... rvo_margin=`, `flight.teacher_margin`): the head-on pair passes with about that much
    more clearance (the gap at contact distance + margin is what RVO's time to collision is measured to)."""
    seps = {}
    for margin in (1.0, 5.0):
        sep, arrived = fly_head_on(1, "rvo", margin=margin)
        assert arrived.all()
        seps[margin] = sep.item()
    assert seps[1.0] > 0 and seps[5.0] >= seps[1.0] + 3.0, seps


@pytest.mark.parametrize("avoid", ["rvo", "repulse"])
def test_the_scripted_adversary_avoids_as_the_scripted_cooperators_do(avoid):
    """Deception, 3 envs: the scripted adversary's command is the same avoidance as the cooperators' toward its nearest
    landmark — RVO (`rvo_command` for its group, the cooperators as movers) or the repulsion — and with RVO the
    adversary sent head on at a cooperator parked on its landmark's line passes it."""
    B = 3
    env = make_env("deception", num_envs=B, n_agents=1, max_agents=1, seed=0, n_obstacles=0)
    td = env.reset()
    lm = T([[[80.0, 0.0, 150.0]]]).expand(B, 1, 3)
    td = td.update(place(env, agents=T([[[0.0, 0.0, 150.0]]]).expand(B, 1, 3),
                         adversary=T([[[-60.0, 0.0, 150.0]]]).expand(B, 1, 3), landmarks=lm))
    pol = ScriptedPolicy(env, avoid=avoid)
    td = pol(td)
    adv = td["adversary", "position"]
    if avoid == "rvo":
        want = pol.rvo_command(td, straight_at(adv, lm) * env.cfg.v_max, "adversary")
    else:
        others = torch.cat([td["agents", "position"], td["obstacles", "position"], adv], 1)
        omask = torch.cat([td["agents", "mask"], td["obstacles", "mask"], td["adversary", "mask"]], 1).float()
        want = pol._fly(adv, lm, others, omask)
    torch.testing.assert_close(td["adversary", "action"], want)
    if avoid == "rvo":
        start = td.clone()
        seps = {}
        for name, p in (("straight", ScriptedPolicy(env, avoid="repulse", repulse=1e-6)), ("rvo", pol)):
            td, sep = start.clone(), torch.full((B,), float("inf"))
            for _ in range(20):  # the cooperator holds its place on the line: the adversary must go round it
                td = p(td)
                td["agents", "action"] = torch.zeros_like(td["agents", "action"])
                td = env.step(td).get("next")
                sep = torch.minimum(sep, td["min_separation"].squeeze(-1))
            seps[name] = sep
        assert (seps["straight"] <= 0).all() and (seps["rvo"] > 0).all(), seps
        assert ((td["adversary", "position"] - lm).norm(dim=-1) <= env.cfg.d_aim).all()  # the RVO one arrives


def test_safety_filter_turns_a_policy_that_flies_head_on_into_one_that_passes():
    """`SafetyFilter` around a policy that commands two UAVs straight at each other's side at full speed: alone
    they touch; filtered by RVO (its command as the preferred velocity) they pass and still arrive."""
    from smaddpg_trl.scripted import SafetyFilter

    class Straight:  # a stand-in for a trained `Policy`: full speed at the other side, no avoidance
        algos, target_groups = {}, set()

        def __init__(self, env, goal):
            self.env, self.goal, self.marker = env, goal, "inner"

        def act(self, td, t, targets, explore):
            td["agents", "action"] = straight_at(td["agents", "position"], self.goal)
            return td, targets or {}, []

    B, seps = 2, {}
    goal = T([[[80.0, 0.0, 150.0], [-80.0, 0.0, 150.0]]]).expand(B, 2, 3)
    for filtered in (False, True):
        env = make_env("planning", num_envs=B, n_agents=2, max_agents=2, seed=0, n_obstacles=0)
        td = env.reset()
        td = td.update(place(env, agents=T([[[-60.0, 0.0, 150.0], [60.0, 0.0, 150.0]]]).expand(B, 2, 3),
                             landmarks=goal))
        pol = Straight(env, goal)
        pol = SafetyFilter(pol) if filtered else pol
        assert pol.marker == "inner"  # the wrapper reads through to the policy
        sep = torch.full((B,), float("inf"))
        for t in range(30):
            td, _, _ = pol.act(td, t, {}, False)
            td = env.step(td).get("next")
            sep = torch.minimum(sep, td["min_separation"].squeeze(-1))
        seps[filtered] = sep
        arrived = (td["agents", "position"] - goal).norm(dim=-1) <= env.cfg.d_aim
        assert arrived.all()
    assert (seps[False] <= 0).all() and (seps[True] > 0).all()
    assert pol.calls == 30 and pol.seconds > 0


def test_evaluate_runs_the_scripted_baseline_in_batch_with_the_safety_record(tmp_path):
    from smaddpg_trl.evaluate import evaluate_scripted

    out = evaluate_scripted("deception", episodes=6, n_agents=3, avoid="rvo", seed=1, num_envs=3)
    assert out["episodes"] == 6 and out["num_envs"] == 3 and out["ms_per_step"] > 0
    for k in ("success", "collision_free", "collisions_uav", "collisions_obstacle", "pseudo_collisions",
              "min_separation", "adv_success"):
        assert k in out and f"{k}_ci95" in out
    assert out["collision_free"] <= out["success"]


@pytest.mark.parametrize("args, says", [
    (["policy=scripted", "scenario=nope", "out=x.json"], "policy=scripted needs scenario= one of"),
    (["policy=scripted", "scenario=planning", "avoid=orca", "out=x.json"], "avoid must be one of ['repulse', 'rvo']"),
    (["policy=scripted", "scenario=planning"], "policy=scripted needs out=<path>.json"),
    (["policy=learned", "run_dir=."], "policy must be 'trained'"),
    (["run_dir=.", "safety_filter=orca", "out=x.json"], "safety_filter must be 'none' or 'rvo'"),
    (["run_dir=.", "safety_filter=rvo"], "safety_filter=rvo needs out=<name>.json other than eval.json"),
    (["run_dir=.", "world=n_obstacles=8"], "world= needs out=<name>.json other than eval.json"),
    (["policy=scripted", "scenario=planning", "world=n_obstaclez=8", "out=x.json"], "unknown parameter 'n_obstaclez'"),
    (["policy=scripted", "scenario=planning", "world=n_obstacles", "out=x.json"], "world takes key=value pairs"),
    (["policy=scripted", "scenario=planning", "rvo_margin=-1", "out=x.json"], "rvo_margin must be >= 0 (metres)"),
    (["policy=scripted", "scenario=planning", "rvo_horizon=0", "out=x.json"], "rvo_horizon must be > 0 (seconds)"),
    (["policy=scripted", "scenario=planning", "avoid=repulse", "rvo_margin=3", "out=x.json"], "tune avoid=rvo"),
    (["run_dir=.", "rvo_margin=3", "out=x.json"], "they need safety_filter=rvo"),
    (["run_dir=.", "actor=best", "out=x.json"], "actor must be 'average' or 'latest', got 'best'"),
    (["run_dir=.", "actor=latest"], "actor=latest needs out=<name>.json other than eval.json"),
    (["run_dir=.", "assign=random"], "assign= needs out=<name>.json other than eval.json"),
    (["run_dir=.", "assign=greedy", "out=x.json"], "assign must be one of learned, index, random, nearest"),
])
def test_evaluate_scripted_bad_input_is_one_line(args, says, tmp_path):
    from tests.train.helpers import run_cli

    p = run_cli("smaddpg_trl.evaluate", *args, cwd=tmp_path)
    assert p.returncode != 0 and says in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x.json").exists()


def test_evaluate_scripted_never_overwrites(tmp_path):
    from tests.train.helpers import run_module

    (tmp_path / "r.json").write_text("{}")
    p = run_module("smaddpg_trl.evaluate", "policy=scripted", "scenario=planning", "out=r.json", cwd=tmp_path)
    assert p.returncode != 0 and "exists already" in p.stderr and (tmp_path / "r.json").read_text() == "{}"
