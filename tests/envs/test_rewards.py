"""Reward terms (eqs. 16–20) and task rewards against hand computations."""

from __future__ import annotations

import pytest
import torch

from smaddpg_trl.envs import make_env

from .helpers import far_obstacles, place

T = torch.tensor


def planning_env(**kw):
    return make_env("planning", num_envs=1, n_agents=2, max_agents=2, seed=0, **kw)


def test_planning_goal_step_and_arrival_terms():
    env = planning_env()
    env.reset()
    # UAV 0: 50 m from target 0; UAV 1: 4 m from target 1 (arrival radius 3 + 7 = 10 m)
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [60.0, 60.0, 150.0]]]),
                landmarks=T([[[50.0, 0.0, 150.0], [64.0, 60.0, 150.0]]]), obstacles=far_obstacles(env))
    r = out["agents", "reward"][0, :, 0]
    assert r[0].item() == pytest.approx(-50 / 100 - 0.1, abs=1e-5)
    assert r[1].item() == pytest.approx(-4 / 100 + 30 - 0.1, abs=1e-5)
    assert out["agents", "assigned"][0].tolist() == [0, 1]  # nearest target when unassigned
    assert out["agents", "arrived"][0].tolist() == [False, True]
    assert out["success"].item() == pytest.approx(0.5)
    assert torch.equal(out["agents", "flight_reward"], out["agents", "reward"])


def test_planning_pseudo_and_real_collisions_between_uavs():
    env = planning_env()
    env.reset()
    lm = T([[[-80.0, -80.0, 150.0], [-80.0, 80.0, 150.0]]])
    # D_col = 2 r_uav = 6 m, D_critic = 6 + 2 * 5 = 16 m
    for gap, term in ((10.0, -10.0), (5.0, -20.0), (17.0, 0.0)):
        out = place(env, agents=T([[[0.0, 0.0, 150.0], [gap, 0.0, 150.0]]]), landmarks=lm, obstacles=far_obstacles(env))
        d0 = ((T([0.0, 0.0, 150.0]) - lm[0, 0]).norm() / 100).item()
        assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-d0 - 0.1 + term, abs=1e-4)
        assert out["collisions"].item() == (2.0 if term == -20.0 else 0.0)
        assert out["pseudo_collisions"].item() == (2.0 if term == -10.0 else 0.0)


def test_planning_obstacle_collision_and_out_of_range():
    env = planning_env()
    env.reset()
    obst = far_obstacles(env).clone()
    obst[0, 0] = T([0.0, 0.0, 160.0])  # 10 m above UAV 0: D_col = 3 + 8 = 11 m -> real collision
    lm = T([[[0.0, 0.0, 120.0], [50.0, 0.0, 150.0]]])
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [105.0, 0.0, 150.0]]]), landmarks=lm, obstacles=obst)
    r = out["agents", "reward"][0, :, 0]
    assert r[0].item() == pytest.approx(-0.30 - 0.1 - 20.0, abs=1e-4)
    # UAV 1 is 5 m outside the task region (x half-extent 100 m): r_out = -2
    assert r[1].item() == pytest.approx(-0.55 - 0.1 - 2.0, abs=1e-4)
    assert out["out_of_range"].item() == 1.0


def test_assignment_overrides_nearest_target():
    env = planning_env()
    env.reset()
    place(env, agents=T([[[0.0, 0.0, 150.0], [60.0, 60.0, 150.0]]]),
          landmarks=T([[[50.0, 0.0, 150.0], [64.0, 60.0, 150.0]]]), obstacles=far_obstacles(env))
    env.assigned = T([[1, 0]])
    out = env._pack(env._outputs(rewards=True))
    d0 = (T([64.0, 60.0]) ).norm().item()
    assert out["agents", "assigned"][0].tolist() == [1, 0]
    assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-d0 / 100 - 0.1, abs=1e-4)


def test_deception_rewards_match_mpe_formula():
    env = make_env("deception", num_envs=1, n_agents=2, max_agents=2, seed=0)
    env.reset()
    env.state["goal"] = T([1])
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [40.0, 40.0, 150.0]]]), adversary=T([[[-50.0, 0.0, 150.0]]]),
                landmarks=T([[[-80.0, -80.0, 150.0], [40.0, 70.0, 150.0]]]), obstacles=far_obstacles(env))
    d_coop = 30.0  # cooperator 1 is 30 m from the goal (landmark 1)
    d_adv = T([90.0, 70.0]).norm().item()
    coop = (d_adv - d_coop) / 100 - 0.1
    assert out["agents", "reward"][0, :, 0].tolist() == pytest.approx([coop, coop], abs=1e-4)
    assert out["adversary", "reward"][0, 0, 0].item() == pytest.approx(-d_adv / 100 - 0.1, abs=1e-4)
    assert out["success"].item() == 0.0 and out["adv_success"].item() == 0.0
    assert out["landmarks", "is_goal"][0].tolist() == [False, True]
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [40.0, 65.0, 150.0]]]))
    assert out["success"].item() == 1.0  # 5 m < r_uav + r_aim


def test_communication_rewards_and_speaker_observation():
    env = make_env("communication", num_envs=1, n_agents=2, max_agents=3, seed=0)
    env.reset()
    env.state["goal"] = T([[2], [0], [1]])  # listener goals (slot 2 inactive)
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [0.0, 50.0, 150.0]]]),
                landmarks=T([[[-60.0, 0.0, 150.0], [0.0, -60.0, 150.0], [60.0, 0.0, 150.0]]]),
                obstacles=far_obstacles(env))
    d = [60.0, T([60.0, 50.0]).norm().item()]
    r = out["agents", "reward"][0, :, 0].tolist()
    assert r[:2] == pytest.approx([-d[0] / 100 - 0.1, -d[1] / 100 - 0.1], abs=1e-4)
    assert r[2] == 0.0  # inactive slot
    assert out["speaker", "reward"].item() == pytest.approx(-(d[0] + d[1]) / 200, abs=1e-4)
    # speaker sees [goal colour one-hot (3), active] per listener slot; the inactive slot is zero
    assert out["speaker", "observation"][0, 0].tolist() == [0, 0, 1, 1, 1, 0, 0, 1, 0, 0, 0, 0]


def test_reward_constants_come_from_config():
    env = planning_env(r_step=-1.0, distance_scale=10.0)
    env.reset()
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [60.0, 60.0, 150.0]]]),
                landmarks=T([[[50.0, 0.0, 150.0], [64.0, 60.0, 150.0]]]), obstacles=far_obstacles(env))
    assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-5.0 - 1.0, abs=1e-4)
