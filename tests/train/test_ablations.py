"""SMADDPG's ablations: no central sync (``algo.central_tau=0``), no elite memory (``algo.memory=round``), shared local
parameters (``algo.share_params=true``), and evaluation with another assignment (``evaluate assign=...``)."""

from __future__ import annotations

import pytest

from smaddpg_trl.buffers import EliteEpisodeBuffer
from smaddpg_trl.trainer import Trainer

from ..buffers.test_elite import episodes
from .helpers import cfg


def test_round_memory_holds_only_the_latest_round():
    buf = EliteEpisodeBuffer(capacity=8, mode="round")
    buf.extend(episodes([1, 5, 2], [6, 6, 12]))
    buf.extend(episodes([4, 3], [6, 6]))
    assert buf.scales == [6] and sorted(buf.entries(6)["rank"].tolist()) == [3.0, 4.0]
    other = EliteEpisodeBuffer(capacity=8)
    other.load_state_dict(buf.state_dict())
    assert other.mode == "round" and sorted(other.entries(6)["rank"].tolist()) == [3.0, 4.0]


@pytest.mark.parametrize("override", ["algo.central_tau=0", "algo.share_params=true"])
def test_without_central_sync_the_local_networks_train_on_their_own(tmp_path, override):
    tr = Trainer(cfg("scenario=planning", "scenario.n_agents=3", override), tmp_path)
    smaddpg = tr.main
    assert smaddpg.syncs == [] and smaddpg.local.central == []
    params = smaddpg.local.actor.module[0].params
    # one network for every slot (no slot dimension), or one per slot with nothing pulling them together
    assert params.batch_size == (() if override.startswith("algo.share_params") else (3,))
    before = params.clone()
    for _ in range(3):
        tr.run_round()
    assert any((a != b).any() for a, b in zip(params.values(True, True), before.values(True, True)))


def test_central_tau_out_of_range_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"algo.central_tau must be in \[0, 1\]"):
        Trainer(cfg("scenario=planning", "scenario.n_agents=3", "algo.central_tau=1.5"), tmp_path)


def test_round_memory_trains(tmp_path):
    tr = Trainer(cfg("scenario=planning", "scenario.n_agents=3", "algo.memory=round"), tmp_path)
    for _ in range(2):
        tr.run_round()
    assert tr.main.elite.mode == "round" and 0 < len(tr.main.elite) <= tr.cfg.trainer.num_envs


@pytest.mark.parametrize("context", [True, False])
def test_the_global_network_reads_the_speakers_slots_only_with_global_context(tmp_path, context):
    tr = Trainer(cfg("scenario=communication", "scenario.n_agents=3", f"algo.global_context={context}"), tmp_path)
    tr.run_round()
    td = tr.env.reset()
    obs = tr.main._inputs(td)[0]
    td["speaker", "observation"] = td["speaker", "observation"] + 1.0  # other goal colours
    assert (tr.main._inputs(td)[0] != obs).any() == context
