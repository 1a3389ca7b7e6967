"""Policies at any scale: a SMADDPG run trained with 3 agent slots evaluates at 8 — the new slots start from
the central parameters θ_N, the global network assigns all of them; runs without θ_N, or whose observation
grows with max_agents, are refused in one line; a network shared by every slot needs nothing new (also MADDPG's,
whose centralised critic acting does not need)."""

from __future__ import annotations

import pytest
import torch

from smaddpg_trl.cli import UserError
from smaddpg_trl.evaluate import evaluate
from smaddpg_trl.policy import Policy
from smaddpg_trl.train import run

from .helpers import cfg

SMALL = ["scenario.n_agents=3", "trainer.eval_episodes=8"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name, over in (("planning", ["scenario=planning", "algo=smaddpg"]),
                       ("deception", ["scenario=deception", "algo=smaddpg"]),
                       ("ddpg", ["scenario=planning", "algo=ddpg", "algo.share_params=false"]),
                       ("ddpg_shared", ["scenario=planning", "algo=ddpg"]),
                       ("maddpg_shared", ["scenario=planning", "algo=maddpg"]),
                       ("communication", ["scenario=communication", "algo=smaddpg"]),
                       ("one_speaker", ["scenario=communication", "algo=smaddpg",
                                        "scenario.world.speaker_per_listener=false"])):
        d = tmp_path_factory.mktemp(name)
        run(cfg(*over, *SMALL), d)
        out[name] = d
    return out


@pytest.mark.parametrize("scenario", ["planning", "deception"])
def test_a_run_trained_at_3_slots_evaluates_at_8(runs, scenario):
    d = runs[scenario]
    state = torch.load(d / "checkpoints" / "last.pt", weights_only=True)
    ev, n, _ = Policy.load(d, num_envs=8, seed=0, n_agents=8)
    algo = ev.algos["algo"]
    assert n == 8 and algo.M == 8 and ev.cfg.scenario.max_agents == 8
    trained = Policy.load(d, num_envs=8, seed=0)[0].algos["algo"]
    for sync, small in zip(algo.syncs, trained.syncs):
        for key, central in sync.central.items(True, True):
            local = sync.local.get(key).data
            assert torch.equal(local[:3], small.local.get(key).data)  # the trained slots keep theirs
            assert torch.equal(local[3:], central.expand_as(local[3:]))  # the new ones start from θ_N
            assert torch.equal(central, small.central.get(key))
    assert state["max_agents"] == 3
    with torch.no_grad():
        r = ev.rollout(torch.full((8,), 8, dtype=torch.long))
    targets = r["decisions"]["algo"]["agents", "target"]
    assert torch.equal(targets.sort(-1).values, torch.arange(8).expand(8, 8))  # the global network assigns all 8
    out = evaluate(d, episodes=8, n_agents=8, num_envs=8)
    assert out["n_agents"] == 8 and 1.0 <= out["assign_ratio"] and "success_ci95" in out
    assert out["path_length"] > 0 and out["path_ratio"] > 0


def test_runs_without_central_parameters_or_with_a_growing_observation_are_refused(runs):
    with pytest.raises(UserError, match=r"n_agents=8 exceeds the run's max_agents=3: ddpg has no central "
                                        r"parameters to start agent slots beyond the trained ones from"):
        Policy.load(runs["ddpg"], num_envs=8, seed=0, n_agents=8)
    with pytest.raises(UserError, match=r"n_agents must be in \[1, max_agents=3\] for this run: communication's "
                                        r"speaker observation grows with max_agents \(12 at 3, 32 at 8\)"):
        Policy.load(runs["one_speaker"], num_envs=8, seed=0, n_agents=8)
    # communication's default speaker has one slot per listener: its observation does not grow
    assert evaluate(runs["communication"], episodes=8, n_agents=8, num_envs=8)["n_agents"] == 8
    Policy.load(runs["ddpg"], num_envs=8, seed=0, n_agents=2)  # at or below the trained scale: every algorithm
    # one network shared by every slot (algo.share_params, DDPG's default) is scale-free: nothing to start from
    assert evaluate(runs["ddpg_shared"], episodes=8, n_agents=8, num_envs=8)["n_agents"] == 8
    # ... and so is MADDPG's: its centralised critic, whose input grows with the slots, is not needed to act
    ev = Policy.load(runs["maddpg_shared"], num_envs=8, seed=0, n_agents=8)[0]
    trained = Policy.load(runs["maddpg_shared"], num_envs=8, seed=0)[0]
    grown, small = (p.algos["algo"].learners["agents"] for p in (ev, trained))
    assert all(torch.equal(a, b) for a, b in zip(grown.actor_params, small.actor_params))
    assert evaluate(runs["maddpg_shared"], episodes=8, n_agents=8, num_envs=8)["n_agents"] == 8


def test_evaluate_with_the_rvo_safety_filter_acts_through_it(runs):
    """``safety_filter=rvo``: the trained policy's commands pass through `SafetyFilter` in `evaluate`'s own rollouts
    (its time per step is counted), reported with the filter named; the unfiltered call has neither."""
    plain = evaluate(runs["planning"], episodes=8, num_envs=8)
    out = evaluate(runs["planning"], episodes=8, num_envs=8, safety_filter="rvo")
    assert out["safety_filter"] == "rvo" and out["filter_ms_per_step"] > 0
    assert "safety_filter" not in plain and out["collision_free"] <= out["success"]


def test_evaluate_in_a_harder_world_than_the_run_trained_in(runs):
    """``world=``: the run's policies in a world with other obstacle counts / moving targets (the obstacle and landmark
    observations are the k nearest, so their sizes do not change); a bad key is one line naming it."""
    out = evaluate(runs["planning"], episodes=8, num_envs=8, world={"n_obstacles": 8, "moving_targets": True})
    assert out["world"] == {"n_obstacles": 8, "moving_targets": True} and "collision_free" in out
    ev = Policy.load(runs["planning"], num_envs=2, seed=0, world={"n_obstacles": 8})[0]
    assert ev.env.world.O == 8
    with pytest.raises(UserError, match="world: .*n_obstaclez"):
        Policy.load(runs["planning"], num_envs=2, seed=0, world={"n_obstaclez": 8})


@pytest.mark.parametrize("name", ["deception", "ddpg", "communication"])
def test_an_exported_policy_evaluates_as_its_run_does_from_a_fraction_of_the_bytes(runs, name, tmp_path):
    from smaddpg_trl.checkpoint import export_policy
    from smaddpg_trl.config import ConfigError

    d = runs[name]
    f = export_policy(d, tmp_path / "policy")
    state = torch.load(f, weights_only=True)
    assert state["policy_only"] and f.stat().st_size < (d / "checkpoints" / "last.pt").stat().st_size / 2
    assert not any(k.startswith(("value_network", "target_")) for side in state["sides"].values()
                   for lr in side["learners"].values() for k in lr["loss"])
    a, b = (evaluate(x, episodes=16, num_envs=16, seed=3) for x in (d, tmp_path / "policy"))
    a.pop("run_dir"), b.pop("run_dir")
    assert a == b
    with pytest.raises(ConfigError, match="exists already"):
        export_policy(d, tmp_path / "policy")
