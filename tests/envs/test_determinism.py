"""Same seed, same episode; another seed, another episode."""

from __future__ import annotations

import torch

from smaddpg_trl.envs import make_env


def rollout(seed, scenario="deception"):
    env = make_env(scenario, num_envs=3, n_agents=4, max_agents=6, seed=seed, moving_targets=True)
    torch.manual_seed(123)  # the random policy of rollout() draws from the global RNG
    return env.rollout(50, break_when_any_done=False)


def test_same_seed_same_rollout():
    a, b = rollout(7), rollout(7)
    assert torch.equal(a["next", "agents", "position"], b["next", "agents", "position"])
    assert torch.equal(a["next", "agents", "reward"], b["next", "agents", "reward"])
    assert torch.equal(a["next", "obstacles", "position"], b["next", "obstacles", "position"])


def test_other_seed_other_layout():
    a, b = rollout(7), rollout(8)
    assert not torch.equal(a["agents", "position"][:, 0], b["agents", "position"][:, 0])


def test_obstacles_and_moving_targets_move_within_their_limits():
    env = make_env("planning", num_envs=4, n_agents=3, max_agents=3, moving_targets=True, seed=2)
    ro = env.rollout(40)
    ob = ro["next", "obstacles", "velocity"].norm(dim=-1)
    lm = ro["next", "landmarks", "velocity"].norm(dim=-1)
    assert ob.max() <= env.cfg.obstacle_speed * (1 + 1e-5) and ob.mean() > 1.0
    assert lm.max() <= env.cfg.target_speed * (1 + 1e-5) and lm.mean() > 0.5
    static = make_env("planning", num_envs=2, n_agents=3, max_agents=3).rollout(10)
    assert (static["next", "landmarks", "velocity"] == 0).all()
    # (the step leaves static landmarks out of the physics, `World.movers`: they stay exactly where they were)
    assert torch.equal(static["next", "landmarks", "position"], static["landmarks", "position"])
