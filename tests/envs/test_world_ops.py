"""The world's faster forms of library ops give the library's results (issue 12: same observations and rewards)."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from smaddpg_trl.envs import make_env


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), tie=st.booleans())
def test_nearest_landmark_is_argmin_with_its_tie_order(seed, n, tie):
    env = make_env("planning", num_envs=16, n_agents=n, max_agents=6, seed=seed)
    env.reset()
    w = env.world
    if tie:  # two landmarks at one place: the first one wins, as with argmin
        p = w.p.clone()
        p[:, w.landmarks.start + 1] = p[:, w.landmarks.start]
        w.p = p
        w.geometry()
    torch.testing.assert_close(w.nearest_landmark(), w.dist[:, w.landmarks].argmin(1), rtol=0, atol=0)


def test_contact_features_of_a_head_on_pair_by_hand():
    """``contact_features``: per UAV / obstacle, the gap now, the smallest gap over the next 5 s at constant
    velocities and the time to it / 5 s (gaps / 10 m, clipped to [-1, 2]); the observation grows by 3 per body."""
    from torchrl.envs.utils import check_env_specs

    env = make_env("planning", num_envs=1, n_agents=2, max_agents=2, seed=0, contact_features=True,
                   k_agents=1, k_obstacles=1)
    env.reset()
    w = env.world
    T = torch.tensor
    p = w.p.clone()
    p[:, :2, 0] = T([[0.0, 40.0], [0.0, 0.0], [150.0, 150.0]])  # UAVs 40 m apart on the x axis
    p[:, w.obstacles, 0] = T([0.0, 30.0, 150.0]).unsqueeze(-1)  # obstacles 30 m beside UAV 0 (at rest)
    v = torch.zeros_like(w.v)
    v[:, :2, 0] = T([[5.0, -5.0], [0.0, 0.0], [0.0, 0.0]])  # head-on at 10 m/s
    w.p, w.v = p, v
    w.geometry()
    uav = w.nearest(w.uav, 1, True)[:, 0, 0]  # UAV 0's view of UAV 1: rel (3), rel vel (3), contact (3), present
    # closest approach at t = 40 / 10 = 4 s, where they overlap (gap 0 - 6 m -> -0.6); the gap now is 34 m -> 2
    torch.testing.assert_close(uav, T([0.4, 0, 0, -1.0, 0, 0, 2.0, -0.6, 0.8, 1.0]), atol=1e-5, rtol=0)
    obs = w.nearest(w.obstacles, 1, True)[:, 0, 0]  # passing beside: closest now (t = 0), gap 30 - 11 = 19 m
    torch.testing.assert_close(obs[6:], T([1.9, 1.9, 0.0, 1.0]), atol=1e-5, rtol=0)
    assert env.scenario.flight_obs_dim() == 6 + 3 + 10 * 2 + 4 * env.cfg.k_landmarks
    check_env_specs(env, seed=0)
