"""Bad input: a ValueError naming the parameter and the allowed values; the env stays usable."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.envs import make_env

from .helpers import actions_for


@pytest.mark.parametrize("kwargs,match", [
    (dict(scenario="swarm"), "unknown scenario 'swarm'.*communication.*deception.*planning"),
    (dict(n_agents=0), r"n_agents must be an integer in \[1, max_agents=12\]"),
    (dict(n_agents=13), r"n_agents must be an integer in \[1, max_agents=12\]"),
    (dict(num_envs=0), "num_envs must be an integer >= 1"),
    (dict(device="cuda:7"), "device 'cuda:7' is not available"),
    (dict(v_max=-1.0), "v_max must be > 0"),
    (dict(theta_max_deg=120.0), r"theta_max_deg must be in \(0, 90\]"),
    (dict(h_min=500.0), "h_min"),
    (dict(warp_drive=True), "unknown parameter 'warp_drive'"),
    (dict(n_obstacles=5, max_obstacles=2), "max_obstacles must be an integer >= n_obstacles=5"),
    (dict(arrival_needs_clearance="maybe"), "arrival_needs_clearance must be true or false, got 'maybe'"),
    (dict(moving_targets=1), "moving_targets must be true or false, got 1"),
    (dict(neighbour_search="grid"),
     r"neighbour_search must be one of \['auto', 'tables', 'chunked', 'streamed', 'spatial'\], got 'grid'"),
])
def test_make_env_rejects_bad_parameters(kwargs, match):
    kw = dict(scenario="planning", num_envs=2, n_agents=6, max_agents=12) | kwargs
    with pytest.raises(ValueError, match=match):
        make_env(kw.pop("scenario"), **kw)


def test_communication_rejects_bad_scenario_parameter():
    with pytest.raises(ValueError, match="n_landmarks must be an integer >= 1"):
        make_env("communication", n_landmarks=0)


@pytest.mark.parametrize("counts", [[0, 3], [3, 7], [2.5, 1.0]])
def test_reset_count_out_of_range(counts):
    env = make_env("planning", num_envs=2, n_agents=3, max_agents=6)
    env.reset()
    with pytest.raises(ValueError, match=r"'n_agents' must hold integers in \[1, max_agents=6\]"):
        env.reset(TensorDict({"n_agents": torch.tensor(counts)}, batch_size=[2]))
    assert env.reset()["agents", "mask"].sum(-1).tolist() == [3, 3]  # still usable


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "shape", "target", "-target"])
def test_bad_actions_raise_and_env_stays_usable(bad):
    env = make_env("deception", num_envs=2, n_agents=3, max_agents=4)
    env.reset()
    a = torch.zeros(2, 4, 3)
    target = None
    if bad == "nan":
        a[0, 1, 2] = float("nan")
        match = r"\('agents', 'action'\) holds NaN or Inf"
    elif bad == "inf":
        a[1, 0, 0] = float("inf")
        match = r"\('agents', 'action'\) holds NaN or Inf"
    elif bad == "-inf":  # (the fast check reads the minimum over every action: the low side must trip it too)
        a[0, 3, 1] = -float("inf")
        match = r"\('agents', 'action'\) holds NaN or Inf"
    elif bad == "shape":
        a = torch.zeros(2, 4, 2)
        match = r"\('agents', 'action'\) has shape \[2, 4, 2\], expected \[2, 4, 3\]"
    elif bad == "-target":
        target = torch.tensor([[0, 0, 0, 0], [0, -1, 0, 0]])
        match = r"\('agents', 'target'\) must be in \[0, 3\]"
    else:
        target = torch.tensor([[0, 1, 9, 0], [0, 0, 0, 0]])
        match = r"\('agents', 'target'\) must be in \[0, 3\]"
    pos = env.world.p.clone()
    with pytest.raises(ValueError, match=match):
        env.step(actions_for(env, a, target))
    assert torch.equal(env.world.p, pos)  # nothing moved
    td = env.reset()
    assert env.step(env.rand_action(td))["next", "agents", "reward"].isfinite().all()
