"""Checkpoints are read with ``weights_only=True``: a crafted file cannot run code, an old-format file is refused
with the one-time conversion command, and the safe form round-trips every object a run's state holds."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.checkpoint import MIGRATE, from_plain, load_checkpoint, main, save_atomic, to_plain
from smaddpg_trl.config import ConfigError


class WritesAFile:
    """Unpickling this runs ``exec``: the attack a shared checkpoint could carry."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return exec, (f"open({self.marker!r}, 'w').write('pwned')",)


def state() -> dict:
    td = TensorDict({"a": torch.arange(6.0).view(3, 2), "n": {"b": torch.ones(3, 1, dtype=torch.bool)}}, [3])
    np.random.seed(3)
    return {"td": td, "list": [td[:1].clone(), torch.zeros(2)], "numpy": np.random.get_state(),
            "random": random.getstate(), "x": 1.5, "s": "text", "none": None}


def same(a, b) -> bool:
    if isinstance(a, TensorDict):
        return isinstance(b, TensorDict) and a.batch_size == b.batch_size and bool((a == b).all())
    if isinstance(a, (torch.Tensor, np.ndarray)):
        return type(a) is type(b) and a.dtype == b.dtype and bool((a == b).all())
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def test_the_safe_form_round_trips_and_holds_no_unsafe_global(tmp_path):
    path = tmp_path / "c.pt"
    save_atomic(state(), path)
    assert torch.serialization.get_unsafe_globals_in_checkpoint(path) == []
    back = load_checkpoint(path, "cpu")
    assert same(state(), back)
    np.random.set_state(back["numpy"])  # NumPy accepts the rebuilt RNG state
    assert same(from_plain(to_plain(state())), state())


def test_a_write_that_fails_midway_keeps_the_earlier_checkpoint_and_says_why_in_one_line(tmp_path, monkeypatch):
    path = tmp_path / "last.pt"
    save_atomic(state(), path)
    good = path.read_bytes()

    def full_disk(obj, f):  # what torch's zip writer raises when the disk fills under it
        f.write(b"PK partial")
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 361106752 vs 361106640")

    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(OSError, match=r"could not write .*last\.pt \(.*unexpected pos.*\); is the disk full\? The "
                                      r"earlier checkpoint is kept"):
        save_atomic({"episode": 16}, path)
    assert path.read_bytes() == good and [f.name for f in tmp_path.iterdir()] == ["last.pt"]  # no temp file left


def test_a_crafted_checkpoint_is_refused_without_running_its_code(tmp_path):
    marker = tmp_path / "pwned.txt"
    path = tmp_path / "last.pt"
    torch.save({"episode": 8, "payload": WritesAFile(marker)}, path)
    proof = tmp_path / "proof.pt"
    proof.write_bytes(path.read_bytes())
    torch.load(proof, weights_only=False)  # the file really is an attack: an unsafe load writes the marker
    assert marker.read_text() == "pwned"
    marker.unlink()
    data = path.read_bytes()
    with pytest.raises(ConfigError, match=r"holds objects a safe load refuses \(builtins.exec\).*left untouched"):
        load_checkpoint(path, "cpu")
    assert not marker.exists() and path.read_bytes() == data


def test_an_old_format_checkpoint_names_the_migration_which_converts_it_once(tmp_path, capsys):
    path = tmp_path / "last.pt"
    torch.save(state(), path)  # pickled TensorDict and NumPy array, as checkpoints before 2026-12-15
    old = path.read_bytes()
    with pytest.raises(ConfigError, match=f"convert it once with: {MIGRATE} {path}"):
        load_checkpoint(path, "cpu")
    assert path.read_bytes() == old
    assert main(["migrate", str(tmp_path)]) == 0
    assert "converted" in capsys.readouterr().out
    assert (tmp_path / "last.pt.unsafe-orig").read_bytes() == old  # the original is kept
    assert same(load_checkpoint(path, "cpu"), state())
    assert main(["migrate", str(path)]) == 0 and "already in the safe format" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="usage: python -m smaddpg_trl.checkpoint migrate"):
        main([])


def test_a_stored_config_of_the_earlier_layout_is_read_on_todays():
    """`upgrade_config`: the flight extension's keys move from ``trainer`` / ``algo`` / ``adversary_algo`` to
    ``flight`` and ``fused`` / ``compile`` become ``backend``; `restore_config` then reads it on today's schemas."""
    from smaddpg_trl.checkpoint import upgrade_config
    from smaddpg_trl.config import restore_config

    old = {"seed": 0, "trainer": {"episodes": 16, "teacher": "rvo", "teacher_margin": 8.0, "near_miss_priority": 5.0},
           "scenario": {"name": "planning"}, "schedule": {}, "logger": {},
           "algo": {"name": "ddpg", "teacher_weight": 1.0, "fused": True, "compile": None},
           "adversary_algo": {"name": "ddpg", "teacher_intervention_weight": 10.0, "fused": False, "compile": False}}
    new = upgrade_config(old)
    assert new["trainer"] == {"episodes": 16} and new["algo"] == {"name": "ddpg", "backend": "auto"}
    assert new["flight"] == {"teacher": "rvo", "teacher_margin": 8.0, "near_miss_priority": 5.0,
                             "algo": {"teacher_weight": 1.0}, "adversary_algo": {"teacher_intervention_weight": 10.0}}
    assert new["adversary_algo"]["backend"] == "torchrl"
    for fused, compiled, want in ((True, True, "compiled"), (True, False, "fused")):
        assert upgrade_config({"algo": {"fused": fused, "compile": compiled}})["algo"] == {"backend": want}
    cfg = restore_config(new)
    assert (cfg.flight.teacher, cfg.flight.teacher_margin, cfg.flight.algo.teacher_weight) == ("rvo", 8.0, 1.0)
    assert cfg.flight.teacher_label == "greedy" and cfg.algo.backend == "auto" and cfg.trainer.episodes == 16
    assert upgrade_config({"algo": {"name": "ddpg"}, "trainer": {}}) == {"algo": {"name": "ddpg"}, "trainer": {}}


def test_a_stored_config_with_a_retired_option_loads_where_it_was_off_and_is_refused_where_it_was_on():
    """`RETIRED` options go from a stored config at their off value (any value for ``contact_horizon``); one that
    was on cannot be rebuilt, and the error names it with its value."""
    from smaddpg_trl.checkpoint import upgrade_config
    from smaddpg_trl.config import restore_config

    def stored():
        return {"seed": 0, "trainer": {}, "schedule": {}, "logger": {},
                "scenario": {"name": "planning", "world": {"contact_features": False, "contact_horizon": 7.0,
                                                            "arrival_needs_margin": False}},
                "algo": {"name": "smaddpg", "set_attention": False, "global_loss": "mle"},
                "adversary_algo": {"name": "ddpg", "set_attention": False},
                "flight": {"algo": {"teacher_interventions_only": False}}}

    new = upgrade_config(stored())
    assert new["scenario"]["world"] == {} and new["algo"] == {"name": "smaddpg"}
    assert new["adversary_algo"] == {"name": "ddpg"} and new["flight"] == {"algo": {}}
    cfg = restore_config(new)
    assert cfg.algo.name == "smaddpg" and "set_attention" not in cfg.algo
    bad = stored()
    bad["algo"]["global_loss"] = "reinforce"
    with pytest.raises(ConfigError, match=r"algo\.global_loss='reinforce', an option this version does not have"):
        upgrade_config(bad)
    bad = stored()
    bad["scenario"]["world"]["contact_features"] = True
    with pytest.raises(ConfigError, match=r"scenario\.world\.contact_features=True"):
        upgrade_config(bad)


def test_a_stored_config_with_a_key_this_version_lacks_is_refused_in_one_line_naming_it():
    """A run from a version with an option this one never had: a `ConfigError` naming the key, not omegaconf's own
    traceback (the CLIs print it as one line, exit code 2)."""
    from smaddpg_trl.config import restore_config

    stored = {"seed": 0, "scenario": {"name": "planning"}, "algo": {"name": "smaddpg", "global_pair": True},
              "adversary_algo": {"name": "ddpg"}}
    with pytest.raises(ConfigError, match=r"does not fit this version at algo\.global_pair: Key 'global_pair' not in"):
        restore_config(stored)
    stored["algo"] = {"name": "smaddpg", "global_updates": "many"}
    with pytest.raises(ConfigError, match=r"at algo\.global_updates"):
        restore_config(stored)
