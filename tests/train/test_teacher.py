"""The flight extension's training teacher (``flight.teacher=rvo``, ``flight.algo.teacher_weight``): the RVO filter
labels every cooperator's command, flies it in whole start-state groups, and the actor loss imitates the label."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.algos.base import GroupLearner
from smaddpg_trl.flight import imitation_loss
from smaddpg_trl.trainer import Trainer

from .helpers import cfg


def imitation(lr: GroupLearner, batch):
    return imitation_loss(lr.actor, batch, lr.group, lr.imitation)


TEACH = ["scenario=planning", "algo=smaddpg", "scenario.n_agents=3", "algo.start_group=4", "flight.teacher=rvo",
         "flight.algo.teacher_weight=1.0", "flight.teacher_envs=0.5", "trainer.warmup_frames=100000000"]


@pytest.mark.parametrize("label", ["greedy", "executed"])
def test_the_teacher_labels_every_command_and_flies_it_in_whole_start_groups(tmp_path, label):
    tr = Trainer(cfg(*TEACH, f"flight.teacher_label={label}"), tmp_path)
    assert tr.teacher.teach.view(-1).tolist() == [True] * 4 + [False] * 4  # 8 envs, groups of 4: the first group
    tr.run_round()
    data = tr.sides["algo"].rb.storage[: len(tr.sides["algo"].rb)]  # steps in order, each the 8 envs in order
    act, lab = data["agents", "action"].view(-1, 8, 3, 3), data["agents", "teacher_action"].view(-1, 8, 3, 3)
    mask = data["agents", "mask"].view(-1, 8, 3)[..., None].expand_as(act)
    if label == "executed":  # the teacher's group flew the label
        assert torch.equal(act[:, :4][mask[:, :4]], lab[:, :4][mask[:, :4]])
    # the others flew the policy's own exploring command, which is not the label
    assert not torch.equal(act[:, 4:][mask[:, 4:]], lab[:, 4:][mask[:, 4:]])
    assert lab.abs().max() <= 1.0 + 1e-6  # a command in the action's range
    assert "agents/loss_teacher" in tr.columns() and "global/loss_nll" in tr.columns()
    assert (tr.teacher.rvo.margin, tr.teacher.rvo.horizon) == (1.0, 10.0)  # the classical baseline's RVO
    # one step by hand: the greedy label is the filter on the actor's greedy command, whatever the noise
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    actor = tr.main.learners["agents"].actor
    greedy = actor(td.select(*actor.in_keys))["agents", "action"]
    want = tr.teacher.filtered(td, greedy)
    if label == "greedy":
        torch.testing.assert_close(td["agents", "teacher_action"], want)
    else:
        assert not torch.allclose(td["agents", "teacher_action"], want)  # the noise is in the label


def test_the_goal_label_is_the_filter_on_straight_flight_at_the_observed_goal(tmp_path):
    """``flight.teacher_label=goal``: the label is the filter on `straight_at` the landmark the UAV observes as its
    goal (``("agents", "assigned")``), whatever the actor commands — so a UAV pushed off its landmark is labelled
    back towards it — and a slot is flagged where the filter changed that straight flight."""
    from smaddpg_trl.scripted import straight_at

    tr = Trainer(cfg(*TEACH, "flight.teacher_label=goal", "flight.algo.teacher_intervention_weight=10.0"), tmp_path)
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    # the actor commands away from everything (+x at full speed): the label must not follow it
    tr.teacher.policy.act = lambda td, t, targets, explore: (
        td.set(("agents", "action"), torch.tensor([1.0, 0.0, 0.0]).expand(8, 3, 3).clone()), targets, [])
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    lm, idx = td["landmarks", "position"], td["agents", "assigned"]
    goal = torch.stack([lm[b, idx[b]] for b in range(8)])  # by hand, env by env
    pref = straight_at(td["agents", "position"], goal)
    to_goal = goal - td["agents", "position"]
    torch.testing.assert_close(pref, to_goal / to_goal.norm(dim=-1, keepdim=True)
                               * (to_goal.norm(dim=-1, keepdim=True) / 20).clamp(max=1))
    label = td["agents", "teacher_action"]
    torch.testing.assert_close(label, tr.teacher.filtered(td, pref))
    flagged = td["agents", "teacher_intervened"]
    assert torch.equal(flagged, (label - pref).abs().amax(-1) > 1e-6)
    # where the filter left the flight alone the label is the straight flight itself, not the actor's +x
    free = ~flagged & td["agents", "mask"]
    assert free.any()
    torch.testing.assert_close(label[free], pref[free])
    assert not torch.allclose(label[free], torch.tensor([1.0, 0.0, 0.0]).expand_as(label[free]))


def test_the_return_label_is_greedy_inside_the_goal_sphere_and_straight_at_the_goal_outside(tmp_path):
    """``flight.teacher_label=return``: a UAV inside its goal's arrival radius (``("agents", "arrived")``) is
    labelled with the filter on the actor's greedy command, one outside with the filter on straight flight at the
    goal."""
    from smaddpg_trl.scripted import straight_at

    tr = Trainer(cfg(*TEACH, "flight.teacher_label=return"), tmp_path)
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    lm, idx = td["landmarks", "position"], td["agents", "assigned"]
    goal = torch.stack([lm[b, idx[b]] for b in range(8)])
    # put the first UAV of every env 4 m from its goal (inside the 10 m radius); the others stay where they start
    pos = td["agents", "position"].clone()
    pos[:, 0] = goal[:, 0] + torch.tensor([4.0, 0.0, 0.0])
    td["agents", "position"] = pos
    d = (goal - pos).norm(dim=-1)
    td["agents", "arrived"] = (d <= tr.env.cfg.d_aim) & td["agents", "mask"]
    inside = td["agents", "arrived"]
    assert inside[:, 0].all() and (~inside[:, 1:]).any()
    tr.teacher.policy.act = lambda td, t, targets, explore: (td, targets, [])
    td["agents", "action"] = torch.zeros(8, 3, 3)
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    actor = tr.main.learners["agents"].actor
    greedy = actor(td.select(*actor.in_keys))["agents", "action"]
    want = torch.where(inside.unsqueeze(-1), tr.teacher.filtered(td, greedy),
                       tr.teacher.filtered(td, straight_at(pos, goal)))
    torch.testing.assert_close(td["agents", "teacher_action"], want)


def test_the_imitation_term_is_the_masked_squared_error_and_pulls_the_actor_to_the_label(tmp_path):
    tr = Trainer(cfg(*TEACH, "flight.algo.teacher_weight=50.0"), tmp_path)
    tr.run_round()
    side = tr.sides["algo"]
    lr: GroupLearner = side.algo.learners["agents"]
    batch = side.rb.sample()
    mask = batch["agents", "mask"]
    mask[0, 0] = False  # an inactive slot counts for nothing, whatever it holds
    batch["agents", "teacher_action"][0, 0] = 1e6
    with torch.no_grad():
        pi = lr.actor(batch.select(*lr.actor.in_keys).clone())["agents", "action"]
        err = ((pi - batch["agents", "teacher_action"]) ** 2).sum(-1)
        want = err[mask].sum() / mask.sum()
        got = imitation(lr, batch)
    torch.testing.assert_close(got, want)
    before = batch["agents", "action"].clone()
    for _ in range(80):
        out = lr.update(batch, side.algo.peers)
    assert torch.equal(batch["agents", "action"], before)
    assert "agents/loss_teacher" in out
    with torch.no_grad():
        assert imitation(lr, batch) < 0.7 * got  # imitating: the actor moved towards the labels


def test_the_intervention_cost_charges_the_filters_correction_to_the_stored_reward_only(tmp_path):
    """``flight.intervention_cost=c``: what the cooperators' learner stores is its reward minus c |f(a) − a| (a the
    flown command clipped to the unit ball, f the filter), 0 in the envs that fly the filtered command; the env's
    reward, which the logged returns sum, is untouched. The teacher computes no label when nothing imitates one."""
    c = 5.0
    tr = Trainer(cfg(*TEACH, "flight.algo.teacher_weight=0.0", f"flight.intervention_cost={c}"), tmp_path)
    assert tr.teacher.label is None
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    # the UAVs start with obstacles around them: fly every UAV straight at the first obstacle so the filter steps in
    pos, obst = td["agents", "position"], td["obstacles", "position"][:, :1]
    tr.teacher.policy.act = lambda td, t, targets, explore: (
        td.set(("agents", "action"), 3.0 * (obst - pos) / (obst - pos).norm(dim=-1, keepdim=True)), targets, [])
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    assert "teacher_action" not in td["agents"].keys()
    a = td["agents", "action"]
    flown_own = 3.0 * (obst - pos) / (obst - pos).norm(dim=-1, keepdim=True)
    want = (tr.teacher.filtered(td.clone().set(("agents", "action"), flown_own)) - flown_own / 3.0).norm(dim=-1)
    got = td["agents", "intervention"].squeeze(-1)
    assert torch.equal(got[:4], torch.zeros_like(got[:4]))  # the teacher's group flies the filtered command
    torch.testing.assert_close(got[4:], want[4:])
    assert (got[4:] > 0.05).any()  # heading into an obstacle: the filter moved some command
    assert torch.equal(a[4:], flown_own[4:])  # the others fly their own (unclipped) command
    td = tr.env.step(td)
    env_reward = td["next", "agents", "flight_reward"].clone()
    tr.store(td)
    stored = tr.sides["algo"].rb.storage[:8]
    assert tr.main.reward_key("agents") == "flight_reward"
    torch.testing.assert_close(stored["next", "agents", "flight_reward"], env_reward - c * td["agents", "intervention"])
    assert torch.equal(td["next", "agents", "flight_reward"], env_reward)  # the env's reward, as the logs see it


def test_the_teacher_flags_the_commands_the_filter_changed(tmp_path):
    """The teacher flags the slots whose label differs from the command it filtered (clipped to the unit ball) — a
    UAV flown straight at an obstacle is flagged, one with nothing in the filter's horizon is not — and the flag is
    stored (``flight.algo.teacher_intervention_weight`` weighs the flagged samples)."""
    tr = Trainer(cfg(*TEACH, "flight.algo.teacher_intervention_weight=10.0", "flight.teacher_label=executed"),
                 tmp_path)
    lr: GroupLearner = tr.main.learners["agents"]
    assert ("agents", "teacher_intervened") in lr.keys()
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    pos, obst = td["agents", "position"], td["obstacles", "position"][:, :1]
    head_on = 3.0 * (obst - pos) / (obst - pos).norm(dim=-1, keepdim=True)
    cmd = torch.where(torch.arange(8).view(8, 1, 1) % 2 == 0, head_on, torch.zeros_like(head_on))
    tr.teacher.policy.act = lambda td, t, targets, explore: (td.set(("agents", "action"), cmd.clone()), targets, [])
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    flag, label = td["agents", "teacher_intervened"], td["agents", "teacher_action"]
    assert flag.dtype == torch.bool and flag.shape == td["agents", "mask"].shape
    moved = (label - cmd / cmd.norm(dim=-1, keepdim=True).clamp_min(1.0)).abs().amax(-1) > 1e-6
    assert torch.equal(flag, moved)
    assert flag.any() and not flag.all()
    tr.store(tr.env.step(td))
    assert torch.equal(tr.sides["algo"].rb.storage[:8]["agents", "teacher_intervened"], flag)


def test_the_teachers_filter_takes_its_margin_and_horizon_from_the_trainer_config(tmp_path):
    tr = Trainer(cfg(*TEACH, "flight.teacher_margin=4.0", "flight.teacher_horizon=12.0"), tmp_path)
    assert (tr.teacher.rvo.margin, tr.teacher.rvo.horizon) == (4.0, 12.0)


def test_the_intervention_weight_weighs_the_imitation_mean_towards_the_changed_commands(tmp_path):
    """``flight.algo.teacher_intervention_weight=c``: the flag is stored and the imitation term is the squared error's
    mean over active slots with weight c on the flagged ones, 1 on the others (by hand on a made batch)."""
    tr = Trainer(cfg(*TEACH, "flight.algo.teacher_intervention_weight=10.0"), tmp_path)
    lr: GroupLearner = tr.main.learners["agents"]
    assert ("agents", "teacher_intervened") in lr.keys()
    tr.run_round()
    batch = tr.sides["algo"].rb.storage[:8].clone()
    batch["agents", "teacher_intervened"] = torch.tensor([[True, False, False]] * 8)
    batch["agents", "mask"][0] = torch.tensor([False, True, True])
    batch["agents", "teacher_action"][:, 0] = 1.0  # a label far from the actor's command on the flagged slot
    with torch.no_grad():
        pi = lr.actor(batch.select(*lr.actor.in_keys).clone())["agents", "action"]
        err = ((pi - batch["agents", "teacher_action"]) ** 2).sum(-1)
        w = batch["agents", "mask"].float() * torch.tensor([10.0, 1.0, 1.0])
        torch.testing.assert_close(imitation(lr, batch), (err * w).sum() / w.sum())
        assert not torch.allclose(imitation(lr, batch), err[batch["agents", "mask"]].mean())


def test_the_collision_free_preset_sets_the_measured_recipe_and_trains(tmp_path):
    """``flight=collision_free`` (conf/flight/): the recipe in one word, under any command-line key."""
    c = cfg("scenario=planning", "scenario.n_agents=3", "algo.start_group=4", "flight=collision_free",
            "algo.hidden=32")
    assert c.scenario.world.arrival_needs_clearance is True and c.algo.hidden == 32  # the user's key wins
    assert (c.flight.algo.teacher_weight, c.flight.algo.teacher_intervention_weight) == (1.0, 10.0)
    assert (c.flight.teacher, c.flight.teacher_label, c.flight.near_miss_priority) == ("rvo", "greedy", 5.0)
    tr = Trainer(c, tmp_path)
    assert (tr.teacher.rvo.margin, tr.teacher.rvo.horizon) == (8.0, 15.0)
    assert tr.env.world.cfg.arrival_needs_clearance
    row = tr.train()
    assert row["episode"] > 0 and "agents/loss_teacher" in tr.columns()
    plain = cfg("scenario=planning")  # off by default: the paper's reward and training
    assert plain.flight.teacher == "none" and "arrival_needs_clearance" not in plain.scenario.world


def test_communication_gets_its_own_collision_free_recipe_on_top_of_the_preset():
    """conf/flight_scenario/collision_free_communication.yaml: under ``flight=collision_free`` communication's
    listeners learn the return label with a 1 m filter and no near-miss replay; the other
    scenarios keep the preset's, and a key on the command line still wins."""
    comm = cfg("scenario=communication", "flight=collision_free")
    tr = comm.flight
    assert (tr.teacher, tr.teacher_label, tr.teacher_margin, tr.teacher_horizon, tr.near_miss_priority) == (
        "rvo", "return", 1.0, 10.0, 1.0)
    assert comm.algo.hidden == 128 and comm.scenario.world.arrival_needs_clearance is True  # the preset underneath
    for other in ("planning", "deception"):
        tr = cfg(f"scenario={other}", "flight=collision_free").flight
        assert (tr.teacher_label, tr.teacher_margin, tr.near_miss_priority) == ("greedy", 8.0, 5.0)
    mine = cfg("scenario=communication", "flight=collision_free", "flight.teacher_label=goal")
    assert mine.flight.teacher_label == "goal"
    assert cfg("scenario=communication").flight.teacher == "none"  # flight=paper, the default: nothing added
    assert cfg("scenario=communication", "flight=paper") == cfg("scenario=communication")


def test_a_taught_adversary_gets_its_own_labels_flies_them_and_imitates_them(tmp_path):
    """``flight.adversary_algo.teacher_weight`` > 0 (deception): the adversary's greedy command through the same
    filter — its reciprocal set is its own group, the cooperators are movers that do not avoid — is its label, stored
    in its side's buffer (drawn k times as often after a near miss there too) and imitated; the teacher's group flies
    it."""
    c = cfg("scenario=deception", "scenario.n_agents=3", "algo.start_group=4", "flight=collision_free",
            "trainer.warmup_frames=100000000")
    assert c.flight.adversary_algo.teacher_weight == 1.0 and c.scenario.world.adversary_contacts is True
    tr = Trainer(c, tmp_path)
    assert set(tr.teacher.actors) == {"agents", "adversary"}
    assert tr.sides["adversary_algo"].near_miss == 5.0
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    actor = tr.sides["adversary_algo"].algo.learners["adversary"].actor
    greedy = actor(td.select(*actor.in_keys))["adversary", "action"]
    want = tr.teacher.filtered(td, greedy, group="adversary")
    torch.testing.assert_close(td["adversary", "teacher_action"], want)
    # the filter sees the cooperators as neighbours: moving them onto the adversary changes its label
    moved = td.clone()
    moved["agents", "position"][:, 0] = td["adversary", "position"][:, 0] + torch.tensor([0.0, 0.0, 30.0])
    moved["agents", "velocity"][:, 0] = torch.tensor([0.0, 0.0, -10.0])
    assert not torch.allclose(tr.teacher.filtered(moved, greedy, group="adversary"), want)
    tr.run_round()
    data = tr.sides["adversary_algo"].rb.storage[: len(tr.sides["adversary_algo"].rb)]
    act, lab = data["adversary", "action"].view(-1, 8, 1, 3), data["adversary", "teacher_action"].view(-1, 8, 1, 3)
    assert not torch.equal(act[:, 4:], lab[:, 4:])  # the others fly the exploring command
    assert "adversary/loss_teacher" in tr.columns() and "agents/loss_teacher" in tr.columns()


def test_with_a_taught_adversary_only_the_cooperators_pay_the_intervention_cost(tmp_path):
    """``flight.intervention_cost`` with deception's adversary taught too: the cooperators' stored reward is charged
    c |f(a) − a| as before, the adversary's stored reward is the env's own (its filter's corrections cost it
    nothing), and no ``(adversary, intervention)`` is written."""
    c = 5.0
    tr = Trainer(cfg("scenario=deception", "scenario.n_agents=3", "algo.start_group=4", "flight=collision_free",
                     f"flight.intervention_cost={c}", "trainer.warmup_frames=100000000"), tmp_path)
    assert set(tr.teacher.actors) == {"agents", "adversary"}
    td = tr.env.reset(TensorDict({"n_agents": torch.full((8,), 3)}, batch_size=[8]))
    # every UAV, the adversary too, flies straight at the first obstacle so that the filter steps in for both groups
    obst = td["obstacles", "position"][:, :1]
    inner = tr.teacher.policy.act

    def at_obstacle(td, t, targets, explore):
        td, targets, decided = inner(td, t, targets, explore)
        for g in ("agents", "adversary"):
            d = obst - td[g, "position"]
            td[g, "action"] = 3.0 * d / d.norm(dim=-1, keepdim=True)
        return td, targets, decided

    tr.teacher.policy.act = at_obstacle
    td, _, _ = tr.teacher.act(td, 0, {}, True)
    assert "intervention" not in td["adversary"].keys()
    cost = td["agents", "intervention"]
    assert (cost[4:] > 0.05).any() and torch.equal(cost[:4], torch.zeros_like(cost[:4]))
    d = obst - td["adversary", "position"]
    # the teacher's envs fly the adversary's filtered command: the filter did correct it there (it pays nothing)
    assert (td["adversary", "action"][:4] - d[:4] / d[:4].norm(dim=-1, keepdim=True)).abs().amax() > 0.05
    td = tr.env.step(td)
    coop_key = ("next", "agents", tr.main.reward_key("agents"))
    adv_algo = tr.sides["adversary_algo"].algo
    adv_key = ("next", "adversary", adv_algo.reward_key("adversary"))
    coop_env, adv_env = td.get(coop_key).clone(), td.get(adv_key).clone()
    tr.store(td)
    coop_stored = tr.sides["algo"].rb.storage[:8]
    adv_stored = tr.sides["adversary_algo"].rb.storage[:8]
    torch.testing.assert_close(coop_stored.get(coop_key), coop_env - c * cost)
    assert torch.equal(adv_stored.get(adv_key), adv_env)
    assert torch.equal(td.get(coop_key), coop_env)  # the env's reward, as the logs see it
