"""Issue 11's training teacher (``trainer.teacher=rvo``, ``algo.teacher_weight``): the RVO filter labels every
cooperator's exploring command, flies it in whole start-state groups, and the actor loss imitates the label."""

from __future__ import annotations

import torch

from smaddpg_trl.algos.base import GroupLearner
from smaddpg_trl.trainer import Trainer

from .helpers import cfg

TEACH = ["scenario=planning", "algo=smaddpg", "scenario.n_agents=3", "algo.start_group=4", "trainer.teacher=rvo",
         "algo.teacher_weight=1.0", "trainer.teacher_envs=0.5", "trainer.warmup_frames=100000000"]


def test_the_teacher_labels_every_command_and_flies_it_in_whole_start_groups(tmp_path):
    tr = Trainer(cfg(*TEACH), tmp_path)
    assert tr.teacher.teach.view(-1).tolist() == [True] * 4 + [False] * 4  # 8 envs, groups of 4: the first group
    tr.run_round()
    data = tr.sides["algo"].rb.storage[: len(tr.sides["algo"].rb)]  # steps in order, each the 8 envs in order
    act, label = data["agents", "action"].view(-1, 8, 3, 3), data["agents", "teacher_action"].view(-1, 8, 3, 3)
    mask = data["agents", "mask"].view(-1, 8, 3)[..., None].expand_as(act)
    assert torch.equal(act[:, :4][mask[:, :4]], label[:, :4][mask[:, :4]])  # the teacher's group flew the label
    # the others flew the policy's own exploring command, which the filter changes (labels differ somewhere)
    assert not torch.equal(act[:, 4:][mask[:, 4:]], label[:, 4:][mask[:, 4:]])
    assert label.abs().max() <= 1.0 + 1e-6  # a command in the action's range
    assert "agents/loss_teacher" in tr.columns()
    assert tr.sides["algo"].algo.learners["agents"].teach and "global/loss_nll" in tr.columns()


def test_the_imitation_term_is_the_masked_squared_error_and_pulls_the_actor_to_the_label(tmp_path):
    tr = Trainer(cfg(*TEACH, "algo.teacher_weight=50.0"), tmp_path)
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
        got = lr.imitation(batch)
    torch.testing.assert_close(got, want)
    before = batch["agents", "action"].clone()
    for _ in range(80):
        out = lr.update(batch, side.algo.peers)
    assert torch.equal(batch["agents", "action"], before)
    assert "agents/loss_teacher" in out
    with torch.no_grad():
        assert lr.imitation(batch) < 0.7 * got  # imitating: the actor moved towards the labels
