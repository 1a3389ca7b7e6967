"""Variable scale: per-env active counts at reset, inert padded slots, partial resets."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.envs import SCENARIOS, make_env

from .helpers import actions_for, far_obstacles, place


def reset_with(env, counts, mask=None):
    td = TensorDict({"n_agents": torch.tensor(counts)}, batch_size=env.batch_size)
    if mask is not None:
        td["_reset"] = torch.tensor(mask).view(-1, 1)
    return env.reset(td)


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_counts_set_per_env_at_reset_and_padded_slots_are_inert(scenario):
    env = make_env(scenario, num_envs=3, n_agents=4, max_agents=6, seed=0)
    td = reset_with(env, [1, 6, 3])
    assert td["agents", "mask"].sum(-1).tolist() == [1, 6, 3]
    mask = td["agents", "mask"]
    pos0 = td["agents", "position"].clone()
    for _ in range(10):
        td = env.step(env.rand_action(td))["next"]
        inactive = ~mask
        assert (td["agents", "observation"][inactive] == 0).all()
        assert (td["agents", "reward"][inactive] == 0).all()
        assert (td["agents", "velocity"][inactive] == 0).all()
        assert torch.equal(td["agents", "position"][inactive], pos0[inactive])  # no physics
        assert (td["agents", "observation"][mask].abs().sum(-1) > 0).all()
    if scenario in ("planning", "deception"):  # one landmark per active agent
        assert td["landmarks", "mask"].sum(-1).tolist() == [1, 6, 3]


def test_inactive_slot_on_top_of_an_active_uav_is_invisible():
    env = make_env("planning", num_envs=1, n_agents=1, max_agents=2, seed=0)
    env.reset()
    p = torch.tensor([[[0.0, 0.0, 150.0], [0.0, 0.0, 150.0]]])  # slot 1 (inactive) overlaps slot 0
    out = place(env, agents=p, landmarks=torch.tensor([[[50.0, 0.0, 150.0], [0.0, 50.0, 150.0]]]),
                obstacles=far_obstacles(env))
    assert out["collisions"].item() == 0 and out["pseudo_collisions"].item() == 0
    obs = out["agents", "observation"][0, 0]
    k_block = obs[9:9 + 7 * env.cfg.k_agents]
    assert (k_block == 0).all()  # no neighbour seen
    assert out["agents", "assigned"][0, 0].item() == 0  # the inactive landmark is never the nearest


def test_neighbour_features_are_body_major_and_sorted_by_distance():
    env = make_env("planning", num_envs=1, n_agents=3, max_agents=3, seed=0)
    env.reset()
    p = torch.tensor([[[0.0, 0.0, 150.0], [40.0, 0.0, 150.0], [0.0, 20.0, 150.0]]])
    out = place(env, agents=p, landmarks=torch.tensor([[[90.0, 90.0, 150.0]] * 3]), obstacles=far_obstacles(env))
    nb = out["agents", "observation"][0, 0, 9:9 + 7 * 3].view(3, 7)
    assert nb[0].tolist() == pytest.approx([0.0, 0.2, 0.0, 0, 0, 0, 1.0])  # nearest first: UAV 2
    assert nb[1].tolist() == pytest.approx([0.4, 0.0, 0.0, 0, 0, 0, 1.0])
    assert nb[2].tolist() == [0.0] * 7  # only two others: zero padding


def test_partial_reset_leaves_other_envs_untouched():
    env = make_env("deception", num_envs=4, n_agents=3, max_agents=5, seed=0)
    td = env.reset()
    for _ in range(5):
        td = env.step(env.rand_action(td))["next"]
    before = td.clone()
    # as a collector does: the current data, a "_reset" mask and (optionally) new counts
    td["_reset"] = torch.tensor([True, False, True, False]).view(-1, 1)
    td["n_agents"] = torch.tensor([5, 2, 2, 2])
    out = env.reset(td)
    assert out["agents", "mask"].sum(-1).tolist() == [5, 3, 2, 3]  # counts change only where reset
    for i in (1, 3):
        assert torch.equal(out["agents", "position"][i], before["agents", "position"][i])
        assert torch.equal(out["agents", "velocity"][i], before["agents", "velocity"][i])
        assert out["step_count"][i].item() == 5
    for i in (0, 2):
        assert out["step_count"][i].item() == 0
        assert (out["agents", "velocity"][i] == 0).all()


def test_scale_change_needs_no_new_env_and_reset_without_counts_keeps_them():
    env = make_env("communication", num_envs=2, n_agents=6, max_agents=12)
    assert reset_with(env, [12, 6])["agents", "mask"].sum(-1).tolist() == [12, 6]
    assert env.reset()["agents", "mask"].sum(-1).tolist() == [12, 6]
    assert reset_with(env, [6, 12])["agents", "mask"].sum(-1).tolist() == [6, 12]


def test_target_action_is_optional_and_held():
    env = make_env("planning", num_envs=2, n_agents=3, max_agents=3, seed=0)
    td = env.reset()
    zero = torch.zeros(2, 3, 3)
    td = env.step(actions_for(env, zero, target=torch.tensor([[2, 1, 0], [0, 2, 1]])))["next"]
    assert td["agents", "assigned"].tolist() == [[2, 1, 0], [0, 2, 1]]
    td = env.step(actions_for(env, zero))["next"]  # no target: the assignment stays
    assert td["agents", "assigned"].tolist() == [[2, 1, 0], [0, 2, 1]]


def test_target_and_obstacle_counts_per_env_at_reset():
    env = make_env("deception", num_envs=3, n_agents=4, max_agents=6, max_obstacles=5, seed=0)
    td = TensorDict({"n_agents": torch.tensor([2, 6, 4]), "n_landmarks": torch.tensor([5, 1, 6]),
                     "n_obstacles": torch.tensor([0, 5, 3])}, batch_size=[3])
    out = env.reset(td)
    assert out["landmarks", "mask"].sum(-1).tolist() == [5, 1, 6]
    assert out["obstacles", "mask"].sum(-1).tolist() == [0, 5, 3]
    for _ in range(30):  # the goal is always an active landmark, whatever the counts
        out = env.reset(td)
        goal = out["landmarks", "is_goal"]
        assert (goal & out["landmarks", "mask"]).sum(-1).tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match=r"'n_obstacles' must hold integers in \[0, obstacle capacity=5\]"):
        env.reset(TensorDict({"n_obstacles": torch.tensor([0, 6, 1])}, batch_size=[3]))
    with pytest.raises(ValueError, match=r"'n_landmarks' must hold integers in \[1, landmark capacity=6\]"):
        env.reset(TensorDict({"n_landmarks": torch.tensor([0, 1, 1])}, batch_size=[3]))


def test_copy_start_gives_identical_rollouts_of_one_start_state():
    import torch

    from smaddpg_trl.envs import make_env

    env = make_env("communication", num_envs=6, n_agents=3, max_agents=4, seed=1)
    env.reset(TensorDict({"n_agents": torch.tensor([1, 2, 3, 4, 2, 1])}, batch_size=[6]))
    td = env.copy_start(torch.tensor([0, 0, 0, 3, 3, 3]))
    for a, b in ((0, 1), (0, 2), (3, 4), (3, 5)):
        assert (td[a] == td[b]).all()
    assert td["agents", "mask"].sum(-1).tolist() == [1, 1, 1, 4, 4, 4]
    act = torch.rand(6, 4, 3) * 2 - 1
    act[1] = act[0]
    td.set(("agents", "action"), act)
    td.set(("speaker", "action"), torch.zeros(6, 1, 12))
    nxt = env.step(td)["next"]
    assert (nxt[0] == nxt[1]).all()  # same start, same actions: same step (obstacles move alike)
    assert not torch.equal(nxt[0]["agents", "position"], nxt[2]["agents", "position"])
