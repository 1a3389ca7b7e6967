"""The training stack end to end on tiny budgets: every algorithm on every scenario, outputs, schedule,
scale-up spawning, evaluation."""

from __future__ import annotations

import csv
import json

import pytest
import torch

from smaddpg_trl.algos import ALGOS, RoundInfo
from smaddpg_trl.assignment import decision_layout, ratio
from smaddpg_trl.config import max_agents
from smaddpg_trl.envs import SCENARIOS
from smaddpg_trl.schedule import Schedule
from smaddpg_trl.trainer import Trainer

from .helpers import cfg, rows, run_module


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_every_algorithm_trains_on_every_scenario(tmp_path, scenario, algo):
    c = cfg(f"scenario={scenario}", f"algo={algo}", "scenario.n_agents=3")
    tr = Trainer(c, tmp_path)
    before = [p.detach().clone() for p in tr.main.learners["agents"].actor_params]
    row = tr.train()
    assert tr.episode == 16 and tr.updates > 0
    after = tr.main.learners["agents"].actor_params
    assert any(not torch.equal(a, b) for a, b in zip(before, after)), "the actor never changed"
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert [int(r["episode"]) for r in rows] == [8, 16]
    need = {"episode", "frames", "n_agents", "reward", "success", "collisions", "fps", "agents/loss_value"}
    if scenario == "deception":
        need |= {"adv_success", "adversary/loss_value"}
    if algo == "smaddpg":
        need.add("global/loss_nll")
    assert need <= set(rows[0]), need - set(rows[0])
    assert int(rows[-1]["frames"]) == 16 * 6 and float(rows[-1]["n_agents"]) == 3
    assert 0.0 <= row["success"] <= 1.0
    assert (tmp_path / "curves.png").stat().st_size > 0
    assert (tmp_path / "checkpoints" / "last.pt").exists() and (tmp_path / "checkpoints" / "best.pt").exists()
    assert {"collision_free", "collisions_uav", "collisions_obstacle", "pseudo_collisions", "min_separation"} <= set(
        rows[0])


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_each_learners_fused_losses_are_its_ddpg_loss_on_a_sampled_batch(tmp_path, scenario, algo):
    """The wiring in the real stack: every learner's backend (its reward key, reward scale, masks, MADDPG's peers'
    next actions) gives its own `DDPGLoss`'s numbers on a batch from its replay buffer."""
    from smaddpg_trl.modules.fused import TorchRLLosses

    c = cfg(f"scenario={scenario}", f"algo={algo}", "scenario.n_agents=3", "trainer.warmup_frames=100000000")
    tr = Trainer(c, tmp_path)
    tr.run_round()
    checked = 0
    for side in tr.sides.values():
        batch = side.rb.sample()
        for lr in side.algo.learners.values():
            if isinstance(lr.losses, TorchRLLosses):
                continue
            b = batch.clone()
            for h in lr.joint:  # what GroupLearner.update writes before either loss
                if h.name != lr.group:
                    side.algo.peers[h.name].target_act(b.get("next"))
            ref_b = b.clone()
            key = ("next", lr.group, lr.reward_key)
            ref_b.set(key, ref_b.get(key) * lr.cfg.reward_scale)
            ref = lr.loss(ref_b)
            a, v = lr.losses(b.clone(), lr.cfg.reward_scale)
            torch.testing.assert_close(a, ref["loss_actor"], atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(v, ref["loss_value"], atol=1e-5, rtol=1e-5)
            checked += 1
    assert checked >= 1


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_each_learners_action_is_its_actor_modules_bit_for_bit(tmp_path, scenario, algo):
    """`GroupLearner.act` runs a flat group's actor through the stacked weights (`fused.mlp`), not the
    `TensorDictModule`: the same actions exactly, greedy and through the policy average, for per-slot and shared
    parameters, at the env's batch and unbatched."""
    for shared in ("false",) if algo == "smaddpg" else ("false", "true"):  # SMADDPG keeps one network per UAV
        c = cfg(f"scenario={scenario}", f"algo={algo}", "scenario.n_agents=3", f"algo.share_params={shared}",
                "algo.policy_ema=0.5")
        tr = Trainer(c, tmp_path / shared)
        td = tr.env.reset()
        checked = 0
        for side in tr.sides.values():
            for lr in side.algo.learners.values():
                if lr.spec.sets:
                    continue
                key = (lr.group, "action")
                for p in lr.actor_params:  # non-trivial weights, and an average that differs from them
                    p.data.normal_()
                torch._foreach_mul_(lr._ema, 0.5)
                assert torch.equal(lr.act(td.clone(), explore=False).get(key), lr.actor(td.clone()).get(key)) is False
                with lr.ema.to_module(lr.actor):
                    ref = lr.actor(td.clone()).get(key)
                assert torch.equal(lr.act(td.clone(), explore=False).get(key), ref)
                lr.ema = None  # greedy without an average, and a single env (no batch dim)
                assert torch.equal(lr.act(td.clone(), explore=False).get(key), lr.actor(td.clone()).get(key))
                one = td[0].clone()
                assert torch.equal(lr.act(one.clone(), explore=False).get(key), lr.actor(one.clone()).get(key))
                checked += 1
        assert checked >= 1


def test_alternating_schedule_is_the_papers_formula():
    s = Schedule([[6, 300], [12, 300]], cycle=True)
    e = torch.arange(0, 3000)
    torch.testing.assert_close(s.n_agents(e), 6 * ((e % 600) // 300) + 6)
    assert s.switches(250, 650) == [(250, 300, 6), (300, 600, 12), (600, 650, 6)]
    once = Schedule([[3, 10], [6, 5]], cycle=False)
    assert once.n_agents(torch.tensor([0, 9, 10, 14, 15, 1000])).tolist() == [3, 3, 6, 6, 6, 6]


def test_schedule_is_applied_per_episode_and_new_agents_start_from_the_central_parameters(tmp_path):
    c = cfg("scenario=planning", "algo=smaddpg", "schedule=phases", "schedule.phases=[[2,8],[4,8]]",
            "schedule.cycle=false", "trainer.num_envs=4")
    assert max_agents(c) == 4
    tr = Trainer(c, tmp_path)
    r = tr.run_round()  # episodes 0-3: N = 2
    assert r["n_agents"].tolist() == [2, 2, 2, 2]
    tr.episode = 6  # episodes 6..9 straddle the switch at 8
    sync = tr.main.syncs[0]
    r = tr.run_round(learn=False)  # begin_round spawns slots 2, 3 from the centre; no update moves them
    assert r["n_agents"].tolist() == [2, 2, 4, 4]
    for key, centre in sync.central.items(True, True):
        torch.testing.assert_close(sync.local.get(key)[2], centre)
        torch.testing.assert_close(sync.local.get(key)[3], centre)


def test_cli_train_then_evaluate(tmp_path):
    run = tmp_path / "run"
    p = run_module("smaddpg_trl.train", "scenario=deception", "algo=smaddpg", f"hydra.run.dir={run}",
                   *[o for o in __import__("tests.train.helpers", fromlist=["TINY"]).TINY], cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "curves" in p.stdout and (run / "metrics.csv").exists() and (run / ".hydra" / "config.yaml").exists()
    own = (run / "eval.json").read_text()  # training's own evaluation: never overwritten
    kept = run_module("smaddpg_trl.evaluate", f"run_dir={run}", "episodes=20", "num_envs=10", "seed=3")
    assert kept.returncode != 0 and "out 'eval.json' exists already in run_dir" in kept.stderr
    assert "Traceback" not in kept.stderr and (run / "eval.json").read_text() == own
    e = run_module("smaddpg_trl.evaluate", f"run_dir={run}", "episodes=20", "num_envs=10", "seed=3", "out=eval_3.json")
    assert e.returncode == 0, e.stderr[-2000:]
    out = json.loads(e.stdout.strip().splitlines()[-1])
    assert out["episodes"] == 20 and out["n_agents"] == 6
    for k in ("success", "adv_success", "reward", "collisions", "goal_dist", "adv_goal_dist", "assign_ratio",
              "nearest_ratio", "random_ratio"):
        lo, hi = out[f"{k}_ci95"]
        assert lo <= out[k] <= hi
    # a one-to-one assignment is never better than the Hungarian optimum of the same layout
    assert min(out["assign_ratio"], out["nearest_ratio"], out["random_ratio"]) >= 1.0 - 1e-9
    assert out["goal_dist"] >= 0 and out["adv_goal_dist"] >= 0
    assert json.loads((run / "eval_3.json").read_text()) == out
    # the same seed gives the same numbers; cross-play against this run's own adversary is the same policy pair
    again = run_module("smaddpg_trl.evaluate", f"run_dir={run}", "episodes=20", "num_envs=10", "seed=3",
                       f"adversary={run}", "out=eval_cross.json")
    assert again.returncode == 0, again.stderr[-2000:]
    out2 = json.loads(again.stdout.strip().splitlines()[-1])
    assert out2["success"] == out["success"] and out2["reward"] == out["reward"]


def test_relative_ranking_compares_rollouts_of_one_start_state(tmp_path):
    c = cfg("scenario=planning", "algo=smaddpg", "algo.rank=relative", "algo.start_group=4",
            "scenario.n_agents=3", "algo.elite_capacity=64", "algo.credit=episode", "algo.memory=best")
    tr = Trainer(c, tmp_path)
    seen = {}
    orig = tr.main.end_round

    def spy(info):
        seen["obs"], seen["returns"] = info.decision.get(("agents", "observation")), info.returns
        return orig(info)

    tr.main.end_round = spy
    tr.run_round()
    obs = seen["obs"].view(2, 4, *seen["obs"].shape[1:])
    assert (obs == obs[:, :1]).all()  # the 4 rollouts of a group start from one state
    ranks = tr.main.elite.entries(3)["rank"]
    assert len(ranks) == 8
    torch.testing.assert_close(ranks.sum(), torch.tensor(0.0), atol=1e-4, rtol=0)  # returns minus group means


def test_slot_credit_weights_each_pick_against_its_start_group(tmp_path):
    c = cfg("scenario=communication", "algo=smaddpg", "algo.start_group=4", "scenario.n_agents=3")
    tr = Trainer(c, tmp_path)
    seen = {}
    orig = tr.main.end_round
    tr.main.end_round = lambda info: (seen.setdefault("info", info), orig(info))[1]
    tr.run_round()
    info = seen["info"]
    mask = info.decision.get(("agents", "mask"))
    adv = info.slot_task.view(2, 4, -1) - info.slot_task.view(2, 4, -1).mean(1, keepdim=True)
    stored = tr.main.elite.entries(3)
    # every kept episode has a positive weight exactly where its slot beat that slot's group mean
    kept = (adv.view(8, -1).clamp_min(0) * mask).sum(-1) > 0
    assert len(stored) == int(kept.sum())
    w = stored["weight"]
    want = adv.view(8, -1)[kept] > 0
    assert torch.equal(w > 0, want & mask[kept])


def test_eq10_on_the_round_alone_raises_the_better_pick_and_lowers_the_worse(tmp_path):
    """``memory=round``: two rollouts of one layout whose first slot took different targets; the one with the higher
    return is the round's only credited episode, so its picks gain log-probability and the other's lose it."""
    c = cfg("scenario=planning", "algo=smaddpg", "algo.memory=round", "algo.start_group=2",
            "scenario.n_agents=2", "algo.global_updates=20", "algo.global_lr=0.02")
    tr = Trainer(c, tmp_path)
    sm = tr.main
    tr.env.reset()
    td = tr.env.copy_start(torch.zeros(tr.env.batch_size[0], dtype=torch.long))  # one layout everywhere
    inputs = sm._inputs(td)
    first = sm.choose_targets(td, explore=False)[0]  # the greedy pick before the round: rollout 0 flies the other
    targets = torch.stack([first.flip(0), first]).repeat(tr.env.batch_size[0] // 2, 1)
    better = torch.tensor([[1.0, 1.0], [0.0, 0.0]]).repeat(tr.env.batch_size[0] // 2, 1)  # rollout 0 wins, both slots
    before = sm.global_net.log_prob(*inputs, targets).detach()
    layout = decision_layout(td, "agents")
    greedy_ratio = ratio(*layout, sm.choose_targets(td, explore=False)).mean().float()
    n = td["agents", "mask"].sum(-1)
    out = sm.end_round(RoundInfo(decision=td, targets=targets, returns=better.mean(-1), n_agents=n,
                                 slot_task=better, slot_flight=better))
    after = sm.global_net.log_prob(*inputs, targets).detach()
    assert (after[0::2, 0] > before[0::2, 0]).all() and (after[1::2, 0] < before[1::2, 0]).all()
    assert "global/loss_nll" in out and len(sm.elite) == tr.env.batch_size[0] // 2  # the winners alone
    # the logged ratio is the greedy pick before eq. 10 fitted this round's layouts, not after
    assert torch.equal(sm.choose_targets(td, explore=False)[0], first.flip(0))
    torch.testing.assert_close(out["global/assign_ratio"], greedy_ratio)
    row = tr.train()  # and a whole run
    assert 0.0 <= row["success"] <= 1.0
    head = open(tmp_path / "metrics.csv").readline().strip().split(",")
    assert {"global/loss_nll", "global/memory", "global/assign_ratio"} <= set(head)


def test_confidence_intervals():
    from scipy.stats import norm

    from smaddpg_trl.stats import ci95

    lo, hi = ci95(torch.tensor([1.0] * 998 + [0.0] * 2))  # Wilson: inside [0, 1], not degenerate
    assert 0.992 < lo < 0.998 and 0.999 < hi <= 1.0
    lo, hi = ci95(torch.zeros(100))
    assert lo == 0.0 and 0.03 < hi < 0.04  # 3.7%: the rule of three's neighbour
    x = torch.arange(100.0) / 10
    lo, hi = ci95(x)  # normal approximation: mean ± z(0.975) sd / sqrt(n)
    half = norm.ppf(0.975) * x.std().item() / 10
    assert abs(lo - (4.95 - half)) < 1e-5 and abs(hi - (4.95 + half)) < 1e-5
    # per-episode fractions (5 of 6 listeners in one episode, all 6 in the other 999): clipped to [0, 1]
    lo, hi = ci95(torch.tensor([5 / 6] + [1.0] * 999))
    assert hi == 1.0 and 0.999 < lo < 1.0


def test_resume_continues_from_the_last_checkpoint(tmp_path, capsys):
    from smaddpg_trl.train import run

    run(cfg("scenario=planning", "scenario.n_agents=2"), tmp_path)
    row = run(cfg("scenario=planning", "scenario.n_agents=2", "trainer.episodes=24", "resume=true"), tmp_path)
    assert "trainer.episodes: 16 -> 24" in capsys.readouterr().err  # what changed is said
    assert row["episode"] == 24
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert [int(r["episode"]) for r in rows] == [8, 16, 24]
    assert int(rows[-1]["frames"]) == 24 * 6


def test_the_training_env_compiles_for_long_runs_only_and_evaluation_steps_eagerly(tmp_path):
    """`trainer.compile_env`'s null rule, the default: runs of >= COMPILE_ENV_STEPS env steps (make train's defaults:
    16000 episodes / 64 envs x 40 steps = 10,000) compile their env, shorter ones (the tests') do not; true / false
    force it; a loaded `Policy` (evaluate, render, eval.json) always steps eagerly."""
    from smaddpg_trl.config import COMPILE_ENV_STEPS, env_compiles
    from smaddpg_trl.policy import Policy

    assert env_compiles(cfg(tiny=False)) and 16000 // 64 * 40 == COMPILE_ENV_STEPS
    assert not env_compiles(cfg("trainer.episodes=15936", tiny=False))  # 249 rounds: 9,960 steps
    assert not env_compiles(cfg())
    assert not env_compiles(cfg("trainer.compile_env=false", tiny=False))
    assert env_compiles(cfg("trainer.compile_env=true"))
    (tmp_path / "tiny").mkdir()
    tr = Trainer(cfg(), tmp_path / "tiny")
    assert not tr.env._compiled
    for run in ("forced", "again"):  # same seed, compiled env: the same metrics.csv (the second from Inductor's cache)
        (tmp_path / run).mkdir(exist_ok=True)
        tr = Trainer(cfg("trainer.compile_env=true", "trainer.episodes=16"), tmp_path / run)
        assert tr.env._compiled
        tr.train()
    a, b = (rows(tmp_path / run / "metrics.csv") for run in ("forced", "again"))
    assert len(a) == 2 and a == b
    pol, _, _ = Policy.load(tmp_path / "forced", num_envs=4, seed=0)
    assert not pol.env._compiled


def test_the_losses_backend_is_chosen_once_from_algo_backend(tmp_path):
    """``algo.backend=auto`` (the default) is the fused losses, compiled from a minibatch of COMPILE_BATCH on; a named
    backend is taken as it is, ``torchrl`` being DDPGLoss itself."""
    from smaddpg_trl.algos.base import COMPILE_BATCH, backend_of
    from smaddpg_trl.modules.fused import FusedDDPG, TorchRLLosses

    assert backend_of(cfg("algo=ddpg").algo) == "fused"  # the tiny runs' minibatch of 64
    assert backend_of(cfg("algo=ddpg", f"algo.batch_size={COMPILE_BATCH}").algo) == "compiled"
    assert backend_of(cfg("algo=ddpg", f"algo.batch_size={COMPILE_BATCH - 1}").algo) == "fused"
    assert backend_of(cfg("algo=ddpg", "algo.backend=fused", "algo.batch_size=1024").algo) == "fused"
    assert type(Trainer(cfg("scenario=planning"), tmp_path / "a").main.learners["agents"].losses) is FusedDDPG
    tr = Trainer(cfg("scenario=planning", "algo.backend=torchrl"), tmp_path / "b")
    assert type(tr.main.learners["agents"].losses) is TorchRLLosses


def test_decoding_over_agent_orders_keeps_the_networks_best_scored_permutation(tmp_path):
    """SMADDPG's greedy assignment: the greedy decode in each rotation of the agent order, mapped back to the index
    order; the kept one is a permutation whose score (its summed log-probability in the order that made it) is the
    highest of the rotations', so never below the index order's own greedy decode (``evaluate assign=index``)."""
    from types import SimpleNamespace

    from smaddpg_trl.evaluate import set_assignment

    tr = Trainer(cfg("scenario=planning", "algo=smaddpg", "scenario.n_agents=5"), tmp_path)
    sm = tr.main
    torch.manual_seed(0)
    with torch.no_grad():  # a sharper random network than the initial one: its orders disagree
        for p in sm.global_net.parameters():
            p.mul_(3.0)
    td = tr.env.reset()
    obs, mask, lm, lm_mask = sm._inputs(td)
    B, M = mask.shape
    kept = sm.choose_targets(td, explore=False)
    set_assignment(SimpleNamespace(algos={"algo": sm}, env=tr.env), "index", seed=0)
    plain = sm.choose_targets(td, explore=False)
    n = int(mask[0].sum())
    assert (kept[:, :n].sort(-1).values == torch.arange(n)).all()  # one target each

    def score(order, assignment):  # the summed log-probability of `assignment` decoded in `order` [B]
        o = order.expand(B, M)
        take = lambda x: x.gather(1, o.view(B, M, *[1] * (x.dim() - 2)).expand_as(x))  # noqa: E731
        return sm.global_net.log_prob(take(obs), take(mask), lm, lm_mask, assignment.gather(1, o)).sum(-1)

    orders = [(torch.arange(M) + k) % M for k in range(M)]
    greedy_in = []  # each rotation's own greedy decode, back in the index order
    for o in orders:
        a, _ = sm.global_net.act(obs[:, o], mask[:, o], lm, lm_mask, greedy=True)
        greedy_in.append(a.gather(1, o.argsort().expand(B, M)))
    scores = torch.stack([score(o, a) for o, a in zip(orders, greedy_in)], 1)  # [B, M]
    want = torch.stack(greedy_in, 1)[torch.arange(B), scores.argmax(1)]
    assert torch.equal(kept[:, :n], want[:, :n]) and torch.equal(greedy_in[0], plain)
    assert (scores.amax(1) >= scores[:, 0] - 1e-5).all()
    assert not torch.equal(kept, plain), "every env kept the index order: the test needs orders that disagree"
