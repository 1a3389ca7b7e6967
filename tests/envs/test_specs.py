"""`check_env_specs` for every scenario and several scales; the SPEC §5 key contract."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from smaddpg_trl.envs import SCENARIOS, make_env


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
@pytest.mark.parametrize("num_envs,n_agents,max_agents", [(1, 1, 1), (3, 3, 6), (2, 6, 12)])
def test_check_env_specs(scenario, num_envs, n_agents, max_agents):
    env = make_env(scenario, num_envs=num_envs, n_agents=n_agents, max_agents=max_agents, seed=1)
    check_env_specs(env, seed=0)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_contract_keys_and_shapes(scenario):
    B, M = 4, 8
    env = make_env(scenario, num_envs=B, n_agents=5, max_agents=M)
    assert env.dt == 1.0
    td = env.rand_step(env.reset())
    for root in (td, td["next"]):
        assert root["agents", "observation"].shape[:2] == (B, M)
        assert root["agents", "mask"].dtype == torch.bool and root["agents", "mask"].shape == (B, M)
        assert root["agents", "position"].shape == (B, M, 3)
        assert root["agents", "velocity"].shape == (B, M, 3)
        assert root["agents", "mask"].sum(-1).tolist() == [5] * B
    assert td["agents", "action"].shape == (B, M, 3)
    assert td["agents", "target"].dtype == torch.int64
    assert td["next", "agents", "reward"].shape == (B, M, 1)
    for k in ("done", "terminated", "truncated"):
        assert td["next", k].shape == (B, 1) and td["next", k].dtype == torch.bool
    assert td["next", "success"].shape == (B, 1)
    extra = {"deception": "adversary", "communication": "speaker"}.get(scenario)
    if extra:
        assert td["next", extra, "reward"].shape == (B, 1, 1)
    if scenario == "deception":
        assert td["next", "adv_success"].shape == (B, 1)


def test_episode_truncates_at_s_max_and_auto_resets_in_rollout():
    env = make_env("planning", num_envs=3, n_agents=2, max_agents=3)
    ro = env.rollout(85, break_when_any_done=False)
    done = ro["next", "done"][:, :, 0]
    assert done[:, 39].all() and done[:, 79].all() and done.sum().item() == 3 * 2
    assert ro["step_count"][:, 40, 0].tolist() == [0, 0, 0]  # the auto-reset restarted the clock


def test_local_observation_size_does_not_depend_on_scale():
    dims = {make_env("planning", n_agents=1, max_agents=m).full_observation_spec["agents", "observation"].shape[-1]
            for m in (1, 6, 12, 48)}
    assert len(dims) == 1


def test_a_scenario_plug_in_is_one_subclass(monkeypatch):
    """A user's scenario registers itself on definition: `make_env`, the specs check, the scripted baseline and
    the trainer's sides (from `Group.side`) take it without editing any list."""
    from smaddpg_trl.envs.scenarios import Scenario
    from smaddpg_trl.envs.scenarios.deception import Deception
    from smaddpg_trl.scripted import ScriptedPolicy

    monkeypatch.setattr(Scenario, "registry", dict(Scenario.registry))  # the definition below is undone after

    class Chase(Deception):
        name = "chase_test"

    assert SCENARIOS is not Scenario.registry and Scenario.registry["chase_test"] is Chase
    monkeypatch.setitem(SCENARIOS, "chase_test", Chase)
    env = make_env("chase_test", num_envs=2, n_agents=3, max_agents=4, seed=0)
    check_env_specs(env, seed=0)
    assert [(g.name, g.side) for g in env.groups] == [("agents", "algo"), ("adversary", "adversary_algo")]
    td = ScriptedPolicy(env)(env.reset())
    assert td["adversary", "action"].abs().max() <= 1 and td["agents", "target"].shape == (2, 4)
