"""The world outside TorchRL: the PettingZoo ParallelEnv adapter (PettingZoo's own API and seed tests) and the
Gymnasium registrations (Gymnasium's env checker), both stepping the same world as the TorchRL env."""

from __future__ import annotations

import numpy as np
import pytest
import torch

pettingzoo = pytest.importorskip("pettingzoo")
import gymnasium as gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

import smaddpg_trl  # noqa: E402, F401  (registers the Gymnasium ids)
from smaddpg_trl.envs import SCENARIOS as SCENARIO_REGISTRY  # noqa: E402
from smaddpg_trl.envs import make_env  # noqa: E402
from smaddpg_trl.interop.pettingzoo import parallel_env  # noqa: E402

SCENARIOS = sorted(SCENARIO_REGISTRY)


@pytest.mark.parametrize("targets", [False, True])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_parallel_api(scenario, targets):
    env = parallel_env(scenario, n_agents=3, targets=targets)
    parallel_api_test(env, num_cycles=100)
    parallel_seed_test(lambda: parallel_env(scenario, n_agents=3, targets=targets), num_cycles=60)
    extra = {"deception": ["adversary_0"], "communication": ["speaker_0"], "planning": []}[scenario]
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2"] + extra


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_pettingzoo_steps_the_same_world_as_the_torchrl_env(scenario):
    n, seed = 3, 7
    pz = parallel_env(scenario, n_agents=n)
    obs, _ = pz.reset(seed=seed)
    ref = make_env(scenario, num_envs=1, n_agents=n, max_agents=n)
    ref.set_seed(seed)  # what reset(seed=) does
    td = ref.reset()
    rng = np.random.default_rng(0)
    steps = 0
    while pz.agents:
        acts = {a: rng.uniform(-1, 1, pz.action_space(a).shape).astype(np.float32) for a in pz.agents}
        for g in ref.groups:
            names = [a for a in pz.possible_agents if pz._slot[a][0] == g.name]
            td.set((g.name, "action"), torch.from_numpy(np.stack([acts[a] for a in names]))[None])
        for a in pz.possible_agents:
            g, i = pz._slot[a]
            spec = next(x for x in ref.groups if x.name == g)
            sets = [td.get((g, k))[0, i].flatten().numpy() for k, _, _ in spec.sets]
            # the observation row, then the group's sets flattened (the deception adversary sees every cooperator)
            np.testing.assert_array_equal(obs[a], np.concatenate([td.get((g, "observation"))[0, i].numpy(), *sets]))
            assert obs[a].shape == pz.observation_space(a).shape
        obs, rew, term, trunc, infos = pz.step(acts)
        td = ref.step(td)["next"]
        for a in rew:
            g, i = pz._slot[a]
            assert rew[a] == pytest.approx(float(td.get((g, "reward"))[0, i, 0]), abs=0)
        steps += 1
    assert steps == ref.cfg.max_steps and all(trunc.values()) and not any(term.values())
    assert infos["uav_0"]["success"] == float(td.get("success")[0, 0])


def test_personality_action_sets_the_targets():
    pz = parallel_env("planning", n_agents=3, targets=True)
    pz.reset(seed=0)
    want = [2, 0, 1]
    pz.step({f"uav_{i}": {"action": np.zeros(3, np.float32), "target": t} for i, t in enumerate(want)})
    assert pz.world.td.get(("agents", "assigned"))[0].tolist() == want
    pz.step({})  # no actions this step: each UAV keeps its landmark
    assert pz.world.td.get(("agents", "assigned"))[0].tolist() == want


@pytest.mark.parametrize("name", ["Planning", "Deception", "Communication"])
def test_gymnasium_registration(name):
    env = gym.make(f"smaddpg_trl/{name}-v0", n_agents=4)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs["agents"].shape[0] == 4 and env.observation_space.contains(obs)
    steps, done = 0, False
    while not done:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert r == pytest.approx(float(info["rewards"]["agents"].mean()))
        done, steps = term or trunc, steps + 1
    assert steps == env.unwrapped.world.max_steps and trunc and not term


def test_gymnasium_make_without_an_import_and_rendering():
    env = gym.make("smaddpg_trl:smaddpg_trl/Deception-v0", n_agents=2, render_mode="rgb_array", targets=True)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.std() > 0


def test_bad_input():
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env("planning", render_mode="human")
    with pytest.raises(ValueError, match="n_agents"):
        parallel_env("planning", n_agents=0)
    pz = parallel_env("planning", n_agents=2)
    pz.reset(seed=0)
    with pytest.raises(ValueError, match="unknown agent 'uav_9'"):
        pz.step({"uav_9": np.zeros(3, np.float32)})
    with pytest.raises(ValueError, match="NaN"):
        pz.step({"uav_0": np.full(3, np.nan, np.float32)})
