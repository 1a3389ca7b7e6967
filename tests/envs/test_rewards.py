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


def test_planning_coverage_reward_is_mpe_cooperative_navigation_on_eq20_terms():
    """``coverage_reward``: every UAV gets the team's mean over targets of −d(target, closest UAV)/100 (+30 while
    covered), plus its own safety terms; both UAVs crowd target 0 here, so target 1's distance is UAV 1's."""
    env = planning_env(coverage_reward=True)
    env.reset()
    # UAV 0 on target 0 (4 m), UAV 1 30 m from target 0 and 60 m from target 1: 34 m apart, no safety term but r_s
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [30.0, -16.0, 150.0]]]),
                landmarks=T([[[4.0, 0.0, 150.0], [90.0, -16.0, 150.0]]]), obstacles=far_obstacles(env))
    team = ((-4 / 100 + 30) + (-60 / 100)) / 2
    assert out["agents", "reward"][0, :, 0].tolist() == pytest.approx([team - 0.1, team - 0.1], abs=1e-4)
    assert out["success"].item() == pytest.approx(0.5)
    # the flight reward (SMADDPG's local critics) is still eq. 20 toward each UAV's own target
    d1 = (26.0**2 + 16.0**2) ** 0.5  # UAV 1's nearest target is target 0
    assert out["agents", "flight_reward"][0, :, 0].tolist() == pytest.approx([-4 / 100 + 30 - 0.1, -d1 / 100 - 0.1],
                                                                            abs=1e-4)
    assert env.scenario.shared_reward == ("agents",) and planning_env().scenario.shared_reward == ()
    with pytest.raises(ValueError, match="coverage_reward must be true or false"):
        planning_env(coverage_reward="yes")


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
        assert out["collisions_uav"].item() == out["collisions"].item() and out["collisions_obstacle"].item() == 0
        assert out["min_separation"].item() == pytest.approx(gap - 6.0, abs=1e-4)  # surface to surface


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
    # the contact is with an obstacle, not a UAV; the closest surfaces: 10 m apart minus 3 + 8 = -1 m
    assert (out["collisions_obstacle"].item(), out["collisions_uav"].item()) == (1.0, 0.0)
    assert out["min_separation"].item() == pytest.approx(-1.0, abs=1e-4)


def test_assignment_overrides_nearest_target():
    env = planning_env()
    env.reset()
    place(env, agents=T([[[0.0, 0.0, 150.0], [60.0, 60.0, 150.0]]]),
          landmarks=T([[[50.0, 0.0, 150.0], [64.0, 60.0, 150.0]]]), obstacles=far_obstacles(env))
    env._assigned = T([[1], [0]])  # [U, B]
    out = env._pack(env._outputs(rewards=True))
    d0 = (T([64.0, 60.0]) ).norm().item()
    assert out["agents", "assigned"][0].tolist() == [1, 0]
    assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-d0 / 100 - 0.1, abs=1e-4)


@pytest.mark.parametrize("safety", [None, True])
def test_deception_rewards_match_mpe_formula(safety):
    # MPE's simple_adversary has no collision terms: make_env("deception") leaves them out unless asked
    kw = {} if safety is None else {"safety_terms": safety}
    env = make_env("deception", num_envs=1, n_agents=2, max_agents=2, seed=0, **kw)
    step = -0.1 if safety else 0.0
    env.reset()
    env.state["goal"] = T([1])
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [40.0, 40.0, 150.0]]]), adversary=T([[[-50.0, 0.0, 150.0]]]),
                landmarks=T([[[-80.0, -80.0, 150.0], [40.0, 70.0, 150.0]]]), obstacles=far_obstacles(env))
    d_coop = 30.0  # cooperator 1 is 30 m from the goal (landmark 1)
    d_adv = T([90.0, 70.0]).norm().item()
    coop = (d_adv - d_coop) / 100 + step
    assert out["agents", "reward"][0, :, 0].tolist() == pytest.approx([coop, coop], abs=1e-4)
    assert out["adversary", "reward"][0, 0, 0].item() == pytest.approx(-d_adv / 100 + step, abs=1e-4)
    assert out["success"].item() == 0.0 and out["adv_success"].item() == 0.0
    assert out["goal_dist"].item() == pytest.approx(d_coop, abs=1e-3)
    assert out["adv_goal_dist"].item() == pytest.approx(d_adv, abs=1e-3)
    assert out["landmarks", "is_goal"][0].tolist() == [False, True]
    # the adversary flies to its nearest landmark (landmark 0 here: 42.4 m vs 114 m) until one is assigned
    assert out["adversary", "assigned"][0].tolist() == [0]
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [40.0, 65.0, 150.0]]]))
    assert out["success"].item() == 1.0  # 5 m < r_uav + r_aim
    if safety:  # two cooperators within each other's critical zone: the −10 pseudo-collision is back
        out = place(env, agents=T([[[0.0, 0.0, 150.0], [10.0, 0.0, 150.0]]]))
        assert out["agents", "reward"][0, 0, 0].item() < coop - 9


def test_deception_cooperators_own_contacts_leave_out_the_adversarys():
    """``collisions`` counts every active UAV in contact; ``collisions_agents`` the cooperators only: the adversary
    inside an obstacle counts in the first, a cooperator touching the adversary in both (it is in contact too)."""
    env = make_env("deception", num_envs=1, n_agents=2, max_agents=2, seed=0, safety_terms=True)
    env.reset()
    lm = T([[[-80.0, -80.0, 150.0], [40.0, 70.0, 150.0]]])
    coop = T([[[0.0, 0.0, 150.0], [40.0, 40.0, 150.0]]])
    obst = far_obstacles(env).clone()
    obst[:, 0] = T([-50.0, 0.0, 152.0])  # the first obstacle 2 m above the adversary: in contact
    out = place(env, agents=coop, adversary=T([[[-50.0, 0.0, 150.0]]]), landmarks=lm, obstacles=obst)
    assert out["collisions"].item() == 1.0 and out["collisions_obstacle"].item() == 1.0
    assert out["collisions_agents"].item() == 0.0
    # the adversary 1 m beside cooperator 0, the obstacle gone: both UAVs in contact, one of them a cooperator
    out = place(env, adversary=T([[[1.0, 0.0, 150.0]]]), obstacles=far_obstacles(env))
    assert out["collisions"].item() == 2.0 and out["collisions_uav"].item() == 2.0
    assert out["collisions_agents"].item() == 1.0


@pytest.mark.parametrize("contacts", [False, True])
def test_deception_adversary_contacts_add_eq17s_real_contact_term_to_the_adversary_alone(contacts):
    """``adversary_contacts=True`` (MPE's reward otherwise): the adversary inside an obstacle gets −d/100 − 20, not the
    pseudo-collision's −10 when it merely shares the goal's neighbourhood with a cooperator, and the cooperators'
    reward is MPE's either way."""
    env = make_env("deception", num_envs=1, n_agents=2, max_agents=2, seed=0, adversary_contacts=contacts)
    env.reset()
    env.state["goal"] = T([1])
    lm = T([[[-80.0, -80.0, 150.0], [40.0, 70.0, 150.0]]])
    coop = T([[[0.0, 0.0, 150.0], [40.0, 40.0, 150.0]]])
    obst = far_obstacles(env).clone()
    obst[:, 0] = T([-50.0, 0.0, 152.0])  # in contact with the adversary
    out = place(env, agents=coop, adversary=T([[[-50.0, 0.0, 150.0]]]), landmarks=lm, obstacles=obst)
    d_adv = T([90.0, 70.0]).norm().item()
    want = -d_adv / 100 - (20.0 if contacts else 0.0)
    assert out["adversary", "reward"][0, 0, 0].item() == pytest.approx(want, abs=1e-4)
    assert out["agents", "reward"][0, :, 0].tolist() == pytest.approx([(d_adv - 30.0) / 100] * 2, abs=1e-4)
    # the adversary 12 m from cooperator 1 (inside the 16 m critical zone, not in contact), the obstacle gone
    out = place(env, adversary=T([[[52.0, 40.0, 150.0]]]), obstacles=far_obstacles(env))
    d_adv = T([12.0, 30.0]).norm().item()
    assert out["adversary", "reward"][0, 0, 0].item() == pytest.approx(-d_adv / 100, abs=1e-4)


@pytest.mark.parametrize("kw", [{}, {"arrival_reward": True}, {"arrival_reward": False}])
def test_deception_arrival_reward_is_eq18_in_mpe_zero_sum_form(kw):
    """``arrival_reward`` (default true): the adversary gets −d/100 + 30 inside r_uav + r_aim of the goal; the
    cooperators (d_adv − min d_coop)/100 + 30 while one of them is inside, − 30 while the adversary is. False:
    MPE's distance terms alone."""
    env = make_env("deception", num_envs=1, n_agents=2, max_agents=2, seed=0, **kw)
    r_a = 30.0 if kw.get("arrival_reward", True) else 0.0
    env.reset()
    env.state["goal"] = T([1])
    lms = T([[[-80.0, -80.0, 150.0], [40.0, 70.0, 150.0]]])
    far = T([90.0, 70.0]).norm().item()  # the adversary at (-50, 0) from the goal at (40, 70)
    # (cooperator 1's position, the adversary's, d_coop, d_adv): both outside / a cooperator inside / both inside
    cases = [((40.0, 40.0), (-50.0, 0.0), 30.0, far), ((40.0, 65.0), (-50.0, 0.0), 5.0, far),
             ((40.0, 65.0), (40.0, 62.0), 5.0, 8.0)]
    for (x1, y1), (xa, ya), d_coop, d_adv in cases:
        out = place(env, agents=T([[[0.0, 0.0, 150.0], [x1, y1, 150.0]]]), adversary=T([[[xa, ya, 150.0]]]),
                    landmarks=lms, obstacles=far_obstacles(env))
        coop_in, adv_in = r_a * (d_coop <= env.cfg.d_aim), r_a * (d_adv <= env.cfg.d_aim)
        assert out["agents", "reward"][0, :, 0].tolist() == pytest.approx(
            [(d_adv - d_coop) / 100 + coop_in - adv_in] * 2, abs=1e-4)
        assert out["adversary", "reward"][0, 0, 0].item() == pytest.approx(-d_adv / 100 + adv_in, abs=1e-4)
    assert out["adv_success"].item() == 1.0 and out["success"].item() == 1.0
    with pytest.raises(ValueError, match="arrival_reward must be true or false"):
        make_env("deception", num_envs=1, n_agents=2, max_agents=2, seed=0, arrival_reward="yes")


def test_deception_adversary_sees_every_cooperator_and_landmark_at_any_scale():
    for M, n in ((3, 2), (6, 6), (12, 7)):
        env = make_env("deception", num_envs=2, n_agents=n, max_agents=M, seed=0)
        td = env.reset()
        # the flat observation's size does not depend on max_agents; the sets hold every cooperator
        assert td["adversary", "observation"].shape == (2, 1, env.scenario.flight_obs_dim())
        uav, lm = td["adversary", "uav_set"], td["adversary", "landmark_set"]
        assert uav.shape == (2, 1, M, 7) and lm.shape == (2, 1, M, 4)
        rel = (td["agents", "position"] - td["adversary", "position"]) / 100.0  # [2, M, 3]
        torch.testing.assert_close(uav[:, 0, :n, :3], rel[:, :n], atol=1e-5, rtol=0)
        assert uav[:, 0, :n, 6].eq(1).all() and uav[:, 0, n:].eq(0).all()  # presence; padded slots all zero
        lrel = (td["landmarks", "position"] - td["adversary", "position"]) / 100.0
        torch.testing.assert_close(lm[:, 0, :n, :3], lrel[:, :n], atol=1e-5, rtol=0)
        assert lm[:, 0, :n, 3].eq(1).all() and lm[:, 0, n:].eq(0).all()


def test_adversary_policy_is_permutation_invariant_and_runs_at_any_scale():
    from smaddpg_trl.modules.local import make_actor

    torch.manual_seed(0)
    small = make_env("deception", num_envs=3, n_agents=3, max_agents=3, seed=1)
    g = next(g for g in small.groups if g.name == "adversary")
    actor = make_actor(g.obs_dim, 1, group="adversary", sets=g.sets, relate=g.relate)
    td = actor(small.reset())
    a = td["adversary", "action"].clone()
    perm = torch.tensor([2, 0, 1])
    td2 = td.clone()
    td2["adversary", "uav_set"] = td["adversary", "uav_set"][:, :, perm]
    td2["adversary", "landmark_set"] = td["adversary", "landmark_set"][:, :, perm]
    torch.testing.assert_close(actor(td2)["adversary", "action"], a)
    # the same network (trained at max_agents = 3) reads a 12-slot world: padding changes nothing
    big = make_env("deception", num_envs=3, n_agents=3, max_agents=12, seed=1)
    tb = big.reset()
    tb["adversary", "observation"] = td["adversary", "observation"]
    tb["adversary", "uav_set"][:, :, :3] = td["adversary", "uav_set"]
    tb["adversary", "landmark_set"][:, :, :3] = td["adversary", "landmark_set"]
    torch.testing.assert_close(actor(tb)["adversary", "action"], a)


def test_communication_rewards_and_speaker_observation():
    env = make_env("communication", num_envs=1, n_agents=2, max_agents=3, seed=0)
    env.reset()
    env.state["goal"] = T([[2], [0], [1]])  # listener goals (slot 2 inactive)
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [0.0, 50.0, 150.0]]]),
                landmarks=T([[[-60.0, 0.0, 150.0], [0.0, -60.0, 150.0], [60.0, 0.0, 150.0]]]),
                obstacles=far_obstacles(env))
    d = [60.0, T([60.0, 50.0]).norm().item()]
    r = out["agents", "reward"][0, :, 0].tolist()
    assert r[:2] == pytest.approx([-d[0] / 100, -d[1] / 100], abs=1e-4)  # MPE: no safety terms by default
    assert r[2] == 0.0  # inactive slot
    assert out["goal_dist"].item() == pytest.approx((d[0] + d[1]) / 2, abs=1e-3)
    assert out["speaker", "reward"].item() == pytest.approx(-(d[0] + d[1]) / 200, abs=1e-4)
    # speaker sees [goal colour one-hot (3), active] per listener slot; the inactive slot is zero
    assert out["speaker", "observation"][0, 0].tolist() == [0, 0, 1, 1, 1, 0, 0, 1, 0, 0, 0, 0]


@pytest.mark.parametrize("kw", [{}, {"arrival_reward": True}, {"arrival_reward": False}])
def test_communication_arrival_reward_adds_eq18_inside_the_radius(kw):
    """``arrival_reward`` (default true): the listener's task term is −d/100 + 30 inside r_uav + r_aim, −d/100
    outside (false: −d/100 alone); the speaker gets the listeners' mean of that."""
    env = make_env("communication", num_envs=1, n_agents=2, max_agents=2, seed=0, **kw)
    r_a = 30.0 if kw.get("arrival_reward", True) else 0.0
    env.reset()
    env.state["goal"] = T([[0], [1]])
    d_in = env.cfg.d_aim - 1.0
    out = place(env, agents=T([[[-60.0 + d_in, 0.0, 150.0], [0.0, 50.0, 150.0]]]),
                landmarks=T([[[-60.0, 0.0, 150.0], [0.0, -60.0, 150.0], [60.0, 0.0, 150.0]]]),
                obstacles=far_obstacles(env))
    r = out["agents", "reward"][0, :, 0].tolist()
    assert r == pytest.approx([-d_in / 100 + r_a, -110.0 / 100], abs=1e-4)
    assert out["speaker", "reward"].item() == pytest.approx((r[0] + r[1]) / 2, abs=1e-4)
    # listener 0 ends nearest its own goal; listener 1 (goal at 110 m) is 78 m from the two others
    assert out["goal_nearest"].item() == pytest.approx(0.5)
    with pytest.raises(ValueError, match="arrival_reward must be true or false"):
        make_env("communication", num_envs=1, n_agents=2, max_agents=2, seed=0, arrival_reward=1)


def test_reward_constants_come_from_config():
    env = planning_env(r_step=-1.0, distance_scale=10.0)
    env.reset()
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [60.0, 60.0, 150.0]]]),
                landmarks=T([[[50.0, 0.0, 150.0], [64.0, 60.0, 150.0]]]), obstacles=far_obstacles(env))
    assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-5.0 - 1.0, abs=1e-4)


@pytest.mark.parametrize("clear", [False, True])
def test_arrival_in_contact_pays_unless_the_arrival_needs_clearance(clear):
    """Eq. 20 at the target in contact: +30 − 20 by default; with arrival_needs_clearance only −20."""
    env = planning_env(arrival_needs_clearance=clear, n_obstacles=1)
    env.reset()
    # UAV 0 on its target (4 m away) and 10 m below an obstacle (D_col = 3 + 8 = 11 m): arrived and in contact
    lm = T([[[4.0, 0.0, 150.0], [-80.0, 80.0, 150.0]]])
    obst = T([[[0.0, 0.0, 160.0]]])
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [80.0, -80.0, 150.0]]]), landmarks=lm, obstacles=obst)
    r = out["agents", "reward"][0, 0, 0].item()
    assert out["agents", "arrived"][0, 0].item() and out["collisions_obstacle"].item() == 1.0
    arrival = 0.0 if clear else 30.0
    assert r == pytest.approx(-4 / 100 - 0.1 - 20.0 + arrival, abs=1e-4)


@pytest.mark.parametrize("rule", ["paper", "clearance"])
def test_arrival_inside_a_critical_zone_pays(rule):
    """At the target with an obstacle 5 m from contact (inside its 2 r_critic = 10 m critical zone, no contact):
    a pseudo-collision, −10; the arrival term +30 is paid by eq. 20 and with clearance; with clearance it is
    withheld in contact."""
    kw = dict(arrival_needs_clearance=True) if rule == "clearance" else {}
    env = planning_env(n_obstacles=1, **kw)
    env.reset()
    lm = T([[[4.0, 0.0, 150.0], [-80.0, 80.0, 150.0]]])
    agents = T([[[0.0, 0.0, 150.0], [80.0, -80.0, 150.0]]])
    # obstacle centre 16 m above UAV 0: surface gap 16 − 11 = 5 m
    out = place(env, agents=agents, landmarks=lm, obstacles=T([[[0.0, 0.0, 166.0]]]))
    assert out["agents", "arrived"][0, 0].item() and out["collisions_obstacle"].item() == 0.0
    assert out["pseudo_collisions"].item() == 1.0
    assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-4 / 100 - 0.1 - 10.0 + 30.0, abs=1e-4)
    out = place(env, agents=agents, landmarks=lm, obstacles=T([[[0.0, 0.0, 160.0]]]))  # 10 m: in contact
    assert out["collisions_obstacle"].item() == 1.0
    arrival = 30.0 if rule == "paper" else 0.0
    assert out["agents", "reward"][0, 0, 0].item() == pytest.approx(-4 / 100 - 0.1 - 20.0 + arrival, abs=1e-4)


def test_communication_per_listener_speaker_gets_each_listeners_goal_term_and_routes_its_message():
    """``speaker_per_listener=true``: speaker slot i sees listener i's goal colour, is active with listener i,
    is rewarded by listener i's task term, and its message reaches listener i alone."""
    from torchrl.envs.utils import check_env_specs

    env = make_env("communication", num_envs=1, n_agents=2, max_agents=3, seed=0, speaker_per_listener=True)
    check_env_specs(env)
    assert env.full_observation_spec["speaker", "observation"].shape == (1, 3, 4)
    assert env.full_action_spec["speaker", "action"].shape == (1, 3, 3)
    env.reset()
    env.state["goal"] = T([[2], [0], [1]])  # listener goals (slot 2 inactive)
    msg = T([[[0.5, -0.5, 0.25], [-1.0, 1.0, 0.0], [0.9, 0.9, 0.9]]])
    env.scenario.extra_commands(env.world, env.state, {"speaker": msg})  # what a step does with the action
    out = place(env, agents=T([[[0.0, 0.0, 150.0], [0.0, 50.0, 150.0]]]),
                landmarks=T([[[-60.0, 0.0, 150.0], [0.0, -60.0, 150.0], [60.0, 0.0, 150.0]]]),
                obstacles=far_obstacles(env))
    d = [60.0, T([60.0, 50.0]).norm().item()]
    assert out["speaker", "reward"][0, :, 0].tolist() == pytest.approx([-d[0] / 100, -d[1] / 100, 0.0], abs=1e-4)
    assert out["speaker", "mask"][0].tolist() == [True, True, False]
    obs = out["speaker", "observation"][0]
    assert obs.tolist() == [[0, 0, 1, 1], [1, 0, 0, 1], [0, 0, 0, 0]]
    # each listener's observation carries its own slot's message (the slot after its flight features)
    lis = out["agents", "observation"][0]
    fd = env.scenario.flight_obs_dim()
    torch.testing.assert_close(lis[0, fd:fd + 3], msg[0, 0])
    torch.testing.assert_close(lis[1, fd:fd + 3], msg[0, 1])


@pytest.mark.parametrize("name", ["planning", "deception", "communication"])
def test_a_scenario_declares_what_its_info_returns_and_its_lead_group(name):
    """`Scenario.info` returns ``success``, the safety counts and exactly the declared `InfoKey`s (logging and
    evaluation read the declaration); the lead group is the env's first group."""
    env = make_env(name, num_envs=2, n_agents=2, max_agents=2, seed=0)
    env.reset()
    sc = env.scenario
    common = {"success", *sc.safety_counts(env.world)}
    assert set(sc.info(env.world, env.state)) == common | {k.name for k in sc.info_keys}
    assert not common & {k.name for k in sc.info_keys}
    assert env.groups[0].name == sc.lead == "agents"
