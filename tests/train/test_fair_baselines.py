"""Fair baselines: MADDPG's critics read every agent of both sides, the adversary may be learned
by any algorithm (SMADDPG included), each side gets its own targets and returns, and what an algorithm
cannot learn is refused in one line."""

from __future__ import annotations

import pytest
import torch

from smaddpg_trl.algos import ALGOS, Algorithm
from smaddpg_trl.config import ConfigError
from smaddpg_trl.envs import SCENARIOS, make_env
from smaddpg_trl.envs.scenarios import Group
from smaddpg_trl.trainer import Trainer

from .helpers import cfg


def _batch(tr, side="algo"):
    """A replay minibatch of a trainer that has run one round."""
    return tr.sides[side].rb.sample()


@pytest.fixture(scope="module")
def comm_maddpg(tmp_path_factory):
    tr = Trainer(cfg("scenario=communication", "algo=maddpg", "scenario.n_agents=3"), tmp_path_factory.mktemp("c"))
    tr.run_round()
    return tr


def test_maddpg_critic_inputs_are_every_agent_of_both_groups(comm_maddpg):
    sp = comm_maddpg.main.learners["speaker"]
    keys = set(sp.critic.in_keys)
    for g in ("agents", "speaker"):
        assert {(g, "observation"), (g, "action"), (g, "mask")} <= keys
    # and the replay buffer keeps what the critics read, now and next
    stored = set(comm_maddpg.sides["algo"].keys)
    assert {("agents", "observation"), ("next", "agents", "observation"), ("agents", "action")} <= stored


def test_the_speakers_critic_changes_when_a_listeners_observation_changes(comm_maddpg):
    sp = comm_maddpg.main.learners["speaker"]
    b = _batch(comm_maddpg).clone()
    q0 = sp.critic(b.clone()).get(("speaker", "state_action_value"))
    b2 = b.clone()
    obs = b2.get(("agents", "observation")).clone()
    obs[:, 1] += 0.5  # listener 1 (active: n_agents = 3)
    b2.set(("agents", "observation"), obs)
    q1 = sp.critic(b2).get(("speaker", "state_action_value"))
    assert (q1 - q0).abs().max() > 1e-4
    # a listener slot flagged inactive does not reach the critic, whatever its observation holds
    b3 = b.clone()
    obs = b3.get(("agents", "observation")).clone()
    obs[:, 2] += 5.0
    mask = b3.get(("agents", "mask")).clone()
    mask[:, 2] = False
    b3.set(("agents", "observation"), obs)
    b3.set(("agents", "mask"), mask)
    b4 = b3.clone()
    b4.set(("agents", "observation"), b.get(("agents", "observation")))
    torch.testing.assert_close(sp.critic(b3).get(("speaker", "state_action_value")),
                               sp.critic(b4).get(("speaker", "state_action_value")))


def test_maddpg_td_target_takes_the_other_agents_next_actions_from_their_target_policies(comm_maddpg):
    lst, sp = comm_maddpg.main.learners["agents"], comm_maddpg.main.learners["speaker"]
    b = _batch(comm_maddpg)
    b.get("next").set(("speaker", "action"), torch.full_like(b.get(("speaker", "action")), 7.0))  # junk
    lst.update(b, comm_maddpg.main.peers)
    want = sp.target_act(b.get("next").clone()).get(("speaker", "action"))
    torch.testing.assert_close(b.get(("next", "speaker", "action")), want)
    assert want.abs().max() <= 1.0  # a tanh policy's action, not the junk


def test_maddpg_critic_spans_the_sides_in_deception(tmp_path):
    tr = Trainer(cfg("scenario=deception", "algo=maddpg", "adversary_algo=maddpg", "scenario.n_agents=3"), tmp_path)
    for side, group in (("algo", "agents"), ("adversary_algo", "adversary")):
        keys = set(tr.sides[side].algo.learners[group].critic.in_keys)
        assert {("agents", "action"), ("adversary", "action"), ("adversary", "uav_set")} <= keys
    adv = tr.sides["adversary_algo"].algo.learners["adversary"]
    before = [p.detach().clone() for p in adv.critic_params]
    tr.train()  # both sides' joint updates, each taking the other side's target actions
    assert tr.updates > 0 and any(not torch.equal(a, b) for a, b in zip(before, adv.critic_params))


@pytest.mark.parametrize("algo", ["ddpg", "smaddpg"])
@pytest.mark.parametrize("adv", sorted(ALGOS))
def test_every_pairing_trains_in_deception(tmp_path, algo, adv):
    extra = ["adversary_algo.assign_step=2", "adversary_algo.start_group=4"] if adv == "smaddpg" else []
    if algo == "smaddpg":
        extra.append("algo.start_group=4")
    tr = Trainer(cfg("scenario=deception", f"algo={algo}", f"adversary_algo={adv}", "scenario.n_agents=3", *extra),
                 tmp_path)
    learner = tr.sides["adversary_algo"].algo.learners["adversary"]
    before = [p.detach().clone() for p in learner.actor_params]
    row = tr.train()
    assert any(not torch.equal(a, b) for a, b in zip(before, learner.actor_params))
    assert 0.0 <= row["adv_success"] <= 1.0 and row["adv_goal_dist"] >= 0
    if adv == "smaddpg":
        assert tr.sides["adversary_algo"].algo.target_group == "adversary"
        assert "global_adversary/loss_nll" in row and "global_adversary/assign_acc" in row
        r = tr.run_round(learn=False, explore=False)
        d = r["decisions"]["adversary_algo"]  # decided at its own step, 2
        assert int(d["step_count"][0]) == 2
        assert d["adversary", "target"].shape == (8, 1)


def test_each_side_gets_its_own_targets_and_returns(tmp_path):
    tr = Trainer(cfg("scenario=deception", "algo=smaddpg", "adversary_algo=smaddpg", "scenario.n_agents=3",
                     "adversary_algo.assign_step=3", "algo.start_group=4", "adversary_algo.start_group=4"), tmp_path)
    seen = {}
    for side in ("algo", "adversary_algo"):
        algo = tr.sides[side].algo
        orig = algo.end_round
        algo.end_round = lambda info, side=side, orig=orig: (seen.__setitem__(side, info), orig(info))[1]
    tr.run_round()
    a, d = seen["algo"], seen["adversary_algo"]
    assert a.targets.shape == (8, 3) and d.targets.shape == (8, 1)
    assert int(a.decision["step_count"][0]) == 0 and int(d.decision["step_count"][0]) == 3
    assert a.slot_task.shape == (8, 3) and d.slot_task.shape == (8, 1)
    # the cooperators' task reward is a team number; the adversary's is its own (−d(adv, goal))
    torch.testing.assert_close(a.slot_task[:, 0], a.slot_task[:, 2])
    assert not torch.allclose(a.slot_task[:, 0], d.slot_task[:, 0])


def test_an_algorithm_that_cannot_learn_a_side_is_refused_in_one_line(tmp_path, monkeypatch):
    class Assigner(Algorithm):
        name = "assigner_probe"
        needs_personality = True

    assert Assigner.supports([Group("speaker", 1, 4, mobile=False)]).startswith("assigner_probe assigns targets")
    assert Assigner.supports([Group("agents", 3, 4, personality=True)]) is None
    # every shipped algorithm can learn every side of every shipped scenario
    for scen in sorted(SCENARIOS):
        groups = make_env(scen, n_agents=2, max_agents=2).groups
        for side in ([g for g in groups if g.side == "algo"], [g for g in groups if g.side == "adversary_algo"]):
            for name in sorted(ALGOS):
                assert not side or ALGOS[name].supports(side) is None
    # a side it cannot learn is refused by the trainer with the algorithm's own reason, before anything is built
    import smaddpg_trl.envs.scenarios.deception as dec

    groups = dec.Deception.groups
    monkeypatch.setattr(dec.Deception, "groups", lambda self: [
        g if g.name != "adversary" else Group(g.name, g.size, g.obs_dim, sets=g.sets, side=g.side)
        for g in groups(self)])
    monkeypatch.setitem(ALGOS, "assigner_probe", Assigner)
    c = cfg("scenario=deception", "scenario.n_agents=3")
    c.adversary_algo.name = "assigner_probe"
    with pytest.raises(ConfigError) as e:
        Trainer(c, tmp_path)
    assert str(e.value) == ("adversary_algo=assigner_probe cannot learn the adversary_algo side of 'deception': "
                            "assigner_probe assigns targets, but none of the groups ['adversary'] takes a "
                            "personality action")


def test_sides_with_different_start_groups_are_refused(tmp_path):
    c = cfg("scenario=deception", "algo=smaddpg", "adversary_algo=smaddpg", "adversary_algo.assign_step=2",
            "algo.start_group=4", "adversary_algo.start_group=2")
    with pytest.raises(ConfigError, match="algo.start_group and adversary_algo.start_group must agree"):
        Trainer(c, tmp_path)
    c = cfg("scenario=deception", "adversary_algo=smaddpg", "adversary_algo.start_group=4")
    with pytest.raises(ConfigError, match=r"adversary_algo.assign_step must be in \[0, S_max=6\), got 10"):
        Trainer(c, tmp_path)


@pytest.mark.parametrize(("ours", "theirs"), [("smaddpg", "ddpg"), ("ddpg", "smaddpg")])
def test_cross_play_against_an_adversary_of_another_algorithm(tmp_path, ours, theirs):
    """Table 3's cross-play: ``evaluate adversary=<run>`` builds the adversary side from that run's own config
    (its algorithm, its assign step) and loads its weights, whatever this run's adversary was."""
    from smaddpg_trl.checkpoint import load_checkpoint
    from smaddpg_trl.evaluate import evaluate
    from smaddpg_trl.policy import Policy
    from smaddpg_trl.train import run

    dirs = {}
    for name, algo in (("ours", ours), ("theirs", theirs)):
        extra = ["adversary_algo.assign_step=2"] if algo == "smaddpg" else []
        dirs[name] = tmp_path / name
        run(cfg("scenario=deception", f"algo={algo}", f"adversary_algo={algo}", "scenario.n_agents=3",
                "trainer.eval_episodes=0", *extra), dirs[name])
    # the adversary run predates a config key (written before `policy_ema` existed): it takes its default
    from smaddpg_trl.checkpoint import save_atomic

    path = dirs["theirs"] / "checkpoints" / "last.pt"
    state = load_checkpoint(path, "cpu")
    del state["config"]["adversary_algo"]["policy_ema"]
    save_atomic(state, path)
    pol, n, adv_from = Policy.load(dirs["ours"], 8, 0, adversary=str(dirs["theirs"]))
    adv = pol.algos["adversary_algo"]
    assert adv.name == theirs and adv_from.startswith(theirs)
    assert pol.algos["algo"].name == ours
    assert pol.assign_step["adversary_algo"] == (2 if theirs == "smaddpg" else pol.assign_step["algo"])
    saved = load_checkpoint(dirs["theirs"] / "checkpoints" / "last.pt", "cpu")["sides"]["adversary_algo"]
    mine = adv.state_dict()["learners"]["adversary"]["loss"]
    theirs_loss = saved["learners"]["adversary"]["loss"]
    assert set(mine.keys()) == set(theirs_loss.keys())
    for k, v in theirs_loss.items():
        torch.testing.assert_close(mine[k], v)
    out = evaluate(dirs["ours"], episodes=16, num_envs=8, adversary=str(dirs["theirs"]))
    assert out["adversary"].startswith(theirs) and 0.0 <= out["adv_success"] <= 1.0


def test_policy_ema_averages_the_actor_and_greedy_acting_uses_it(tmp_path):
    """``algo.policy_ema``: after every gradient step the average moves by SoftUpdate's rule toward the latest
    actor, greedy acting reads the average (noisy acting the latest actor), and a checkpoint carries it."""
    c = cfg("scenario=communication", "algo=maddpg", "scenario.n_agents=1", "algo.policy_ema=0.25",
            "trainer.warmup_frames=100000000")
    tr = Trainer(c, tmp_path)
    tr.run_round()
    lr = tr.main.learners["agents"]
    ema = [t.clone() for t in lr._ema]
    assert all(torch.equal(e, p) for e, p in zip(ema, lr.actor_params))  # it starts at the initial actor
    batch = tr.sides["algo"].rb.sample()
    for _ in range(3):
        lr.update(batch.clone(), tr.main.peers)
        ema = [e + 0.25 * (p.detach() - e) for e, p in zip(ema, lr.actor_params)]
        for e, got in zip(ema, lr._ema):
            torch.testing.assert_close(got, e, atol=1e-6, rtol=1e-6)
    assert any(not torch.allclose(e, p) for e, p in zip(lr._ema, lr.actor_params))
    td = batch[:8].clone()
    greedy = lr.act(td.clone(), explore=False).get(("agents", "action"))
    with lr.ema.to_module(lr.actor):
        by_ema = lr.actor(td.clone()).get(("agents", "action"))
    latest = lr.actor(td.clone()).get(("agents", "action"))
    torch.testing.assert_close(greedy, by_ema)
    assert not torch.allclose(greedy, latest)
    # `evaluate actor=latest` acts greedily with the latest actor instead
    from types import SimpleNamespace

    from smaddpg_trl.evaluate import use_latest_actor

    ema_copy = lr.ema
    use_latest_actor(SimpleNamespace(algos={"algo": tr.main}))
    torch.testing.assert_close(lr.act(td.clone(), explore=False).get(("agents", "action")), latest)
    lr.ema = ema_copy
    # a checkpoint round trip restores the average, not the actor
    state = tr.main.state_dict()
    tr2 = Trainer(c, tmp_path / "b")
    tr2.main.load_state_dict(state)
    for a, b in zip(tr2.main.learners["agents"]._ema, lr._ema):
        torch.testing.assert_close(a, b)
    # ... and one written without it starts the average from the loaded actor
    del state["learners"]["agents"]["policy_ema"]
    tr2.main.load_state_dict(state)
    for a, b in zip(tr2.main.learners["agents"]._ema, lr.actor_params):
        torch.testing.assert_close(a, b.detach())


@pytest.mark.parametrize(("args", "needle"), [
    (["algo=maddpg", "algo.policy_ema=0"], r"algo.policy_ema must be null or in \(0, 1\], got 0"),
    (["algo=smaddpg", "algo.policy_ema=0.01"], r"algo.policy_ema must be null for smaddpg"),
])
def test_policy_ema_out_of_range_is_refused(args, needle):
    from smaddpg_trl.config import validate

    with pytest.raises(ConfigError, match=needle):
        validate(cfg("scenario=communication", *args))


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_every_algorithm_trains_with_a_per_listener_speaker(tmp_path, algo):
    """``speaker_per_listener``: the speaker group has one slot per listener (masked with it); every algorithm
    trains it, and a MADDPG critic reads all of its slots."""
    c = cfg("scenario=communication", f"algo={algo}", "scenario.n_agents=3", "scenario.max_agents=4",
            "scenario.world.speaker_per_listener=true")
    tr = Trainer(c, tmp_path)
    sp = tr.main.learners["speaker"]
    before = [p.detach().clone() for p in sp.actor_params]
    tr.train()
    assert any(not torch.equal(a, b) for a, b in zip(before, sp.actor_params)), "the speaker never learned"
    batch = tr.sides["algo"].rb.sample()
    assert batch.get(("speaker", "observation")).shape[-2:] == (4, 4)
    assert (batch.get(("speaker", "mask")) == batch.get(("agents", "mask"))).all()
    if algo == "maddpg":
        assert {("speaker", "observation"), ("agents", "observation")} <= set(sp.critic.in_keys)


def test_maddpg_default_critic_is_agent_centric_and_each_slot_sees_its_own_agent_first(tmp_path):
    """conf/algo/maddpg.yaml turns `MADDPGConfig.ego_critic` on: with the per-listener speaker the listeners' critic
    input for slot i starts with listener i's observation and action, and the speaker block with speaker slot i's."""
    c = cfg("scenario=communication", "algo=maddpg", "scenario.n_agents=3", "scenario.max_agents=3",
            "scenario.world.speaker_per_listener=true")
    assert c.algo.ego_critic is True
    tr = Trainer(c, tmp_path)
    tr.run_round()
    lst = tr.main.learners["agents"]
    assert lst.losses.inv is not None  # the fused losses read the rotated layout too
    b = tr.sides["algo"].rb.sample()[:64].clone()
    x = lst.critic[0](b.clone()).get(("agents", "_critic_in"))  # [64, 3 slots, F (+ ids)]
    own = torch.cat([b.get(("agents", "observation")), b.get(("agents", "action"))], -1)
    own = own * b.get(("agents", "mask")).unsqueeze(-1)
    sp = torch.cat([b.get(("speaker", "observation")), b.get(("speaker", "action"))], -1)
    sp = sp * b.get(("speaker", "mask")).unsqueeze(-1)
    per, start = own.shape[-1], 3 * own.shape[-1]  # the joint vector: the listeners' blocks, then the speaker's
    for i in range(3):
        order = [(i + j) % 3 for j in range(3)]
        torch.testing.assert_close(x[:, i, :start], own[:, order].flatten(1))
        torch.testing.assert_close(x[:, i, start : start + 3 * sp.shape[-1]], sp[:, order].flatten(1))
    assert x[:, 1, :per].equal(own[:, 1])


NAMED = {"deception": ("deception_mpe", True), "communication": ("communication_arrival", False)}


@pytest.mark.parametrize("scenario", ["deception", "communication"])
@pytest.mark.parametrize("algo", ["smaddpg", "maddpg", "ddpg"])
def test_every_algorithm_learns_one_task_reward_by_default(scenario, algo):
    """One task reward for every algorithm and side: deception has eq. 18's r_a by default (``deception_mpe``: MPE's
    distance-only form), communication MPE's distance-only form with one speaker slot per listener
    (``communication_arrival``: with r_a)."""
    from smaddpg_trl.policy import make_run_env

    named, arrival = NAMED[scenario]
    for preset, r_a in ((scenario, arrival), (named, not arrival)):
        c = cfg(f"scenario={preset}", f"algo={algo}")
        assert c.scenario.name == scenario
        env = make_run_env(c, 1, 6)
        assert env.scenario.params["arrival_reward"] is r_a
        if scenario == "communication":
            assert env.scenario.params["speaker_per_listener"] is True


@pytest.mark.parametrize("scenario", ["deception", "communication"])
@pytest.mark.parametrize("flight", ["paper", "collision_free"])
def test_the_named_reward_preset_differs_from_its_scenario_in_the_arrival_term_alone(scenario, flight):
    from omegaconf import OmegaConf

    named, arrival = NAMED[scenario]
    a, b = (OmegaConf.to_container(cfg(f"scenario={s}", f"flight={flight}", tiny=False)) for s in (scenario, named))
    assert b["scenario"]["world"].pop("arrival_reward") is not arrival
    a["scenario"]["world"].pop("arrival_reward", None)
    assert a == b


def test_action_reg_adds_mpe_pre_activation_penalty(tmp_path):
    """``algo.action_reg`` c: the actor loss gains c · mean over active slots of mean(pre-tanh action²) (Lowe et
    al.'s p_reg), for per-slot MLP actors and set actors alike, padded slots left out; its gradient reaches the
    actor; 0 (the default) leaves the loss as it was."""
    c = cfg("scenario=deception", "algo=ddpg", "adversary_algo=ddpg", "scenario.n_agents=2", "scenario.max_agents=3",
            "algo.action_reg=0.5", "adversary_algo.action_reg=0.5")
    tr = Trainer(c, tmp_path)
    tr.run_round()
    for side, g in (("algo", "agents"), ("adversary_algo", "adversary")):
        batch, lr = _batch(tr, side), tr.sides[side].algo.learners[g]
        base, _ = lr.losses(batch.clone(), lr.cfg.reward_scale)
        if lr.spec.sets:
            pre = lr.actor.module.net(*(batch.get(k) for k in lr.actor.in_keys))
        else:
            pre = lr.actor.module[0](batch.get((g, "observation")))
        mask = batch.get((g, "mask"))
        assert pre.shape[:-1] == mask.shape and (g != "agents" or not mask.all())  # a padded slot is left out
        per_slot = pre.pow(2).mean(-1)
        want = base + 0.5 * per_slot[mask].sum() / mask.sum()
        assert torch.isclose(torch.tanh(pre), lr.actor(batch.clone()).get((g, "action"))).all()
        got = lr.update(batch.clone(), tr.main.peers)[f"{g}/loss_actor"]
        torch.testing.assert_close(got, want.detach(), rtol=1e-5, atol=1e-6)
    plain = Trainer(cfg("scenario=deception", "algo=ddpg", "scenario.n_agents=2"), tmp_path / "plain")
    assert plain.main.cfg.action_reg == 0.0


def test_action_reg_below_zero_is_refused():
    from smaddpg_trl.config import validate

    with pytest.raises(ConfigError, match=r"algo.action_reg must be >= 0, got -1"):
        validate(cfg("scenario=deception", "algo=ddpg", "algo.action_reg=-1"))
