"""A run people can trust: kill -9 then resume continues exactly, same seed same metrics, NaN stops the run
with the last good checkpoint kept, checkpoints are written atomically."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from smaddpg_trl.checkpoint import load_checkpoint, save_atomic

from .helpers import TINY, cli_env, rows, run_module

# 14 rounds of 8 episodes of 10 steps; a checkpoint every 2 rounds; SMADDPG (central sync, global network,
# elite memory) against a DDPG adversary: every piece of state a checkpoint must carry is in play
LONG = [o for o in TINY if not o.startswith(("trainer.episodes", "trainer.checkpoint_every", "+scenario.world.max_"))]
LONG += ["trainer.episodes=112", "trainer.checkpoint_every=16", "+scenario.world.max_steps=10", "trainer.threads=1",
         "scenario=deception", "scenario.n_agents=3", "algo=smaddpg", "algo.start_group=4", "algo.global_batch=16"]


def start(run_dir: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "smaddpg_trl.train", *LONG, f"hydra.run.dir={run_dir}", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=cli_env(),
                            cwd=run_dir.parent)


def kill_after(p: subprocess.Popen, metrics: Path, n_rows: int, rng: random.Random) -> None:
    """SIGKILL once ``metrics`` has ``n_rows`` rows, plus a random 0–150 ms: any moment of a round, checkpoint
    writes included."""
    t0 = time.time()
    while len(rows(metrics)) < n_rows:
        assert p.poll() is None, f"the run ended before it could be killed: {p.stderr.read()[-1500:]}"
        assert time.time() - t0 < 240, "the run made no progress"
        time.sleep(0.005)
    time.sleep(rng.uniform(0.0, 0.15))
    assert p.poll() is None, "the run ended before it could be killed"
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert p.returncode == -signal.SIGKILL


def test_kill_9_at_any_moment_then_resume_continues_exactly(tmp_path):
    rng = random.Random()  # unseeded: every test run kills at other moments (the kill points are printed)
    ref, victim = tmp_path / "reference", tmp_path / "victim"
    reference = start(ref)
    p = start(victim)
    first = rng.randint(1, 6)
    kill_after(p, victim / "metrics.csv", first, rng)
    print("killed after", len(rows(victim / "metrics.csv")), "rows")  # pytest -s shows where
    # resume=true in the same hydra.run.dir; killed again, then resume=<run_dir> from elsewhere
    mode = "resume=true"
    if not (victim / "checkpoints" / "last.pt").exists():  # killed before the first checkpoint (episode 16)
        refused = subprocess.run([sys.executable, "-m", "smaddpg_trl.train", *LONG, f"hydra.run.dir={victim}",
                                  "resume=true"], capture_output=True, text=True, env=cli_env(), cwd=tmp_path)
        assert refused.returncode == 2 and "resume: no checkpoint at" in refused.stderr, refused.stderr[-1500:]
        mode = "resume=auto"  # nothing to continue from: auto starts over in the same directory
    p = start(victim, mode)
    kill_after(p, victim / "metrics.csv", rng.randint(max(first, 7), 11), rng)
    print("killed again after", len(rows(victim / "metrics.csv")), "rows")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    last = subprocess.run([sys.executable, "-m", "smaddpg_trl.train", *LONG, f"resume={victim}",
                           f"hydra.run.dir={elsewhere / 'hydra'}"], capture_output=True, text=True, env=cli_env(),
                          cwd=elsewhere, timeout=300)
    assert last.returncode == 0, last.stderr[-2000:]
    assert reference.wait(timeout=300) == 0, reference.stderr.read()[-2000:]

    got, want = rows(victim / "metrics.csv"), rows(ref / "metrics.csv")
    assert [int(r["episode"]) for r in got] == list(range(8, 113, 8))  # no episode twice, none missing
    assert got == want  # and every value as in the uninterrupted run: the resume is exact
    state = load_checkpoint(victim / "checkpoints" / "last.pt", "cpu")
    assert state["episode"] == 112
    # a kill during a write leaves last.pt.tmp<pid> (the old last.pt intact); the next checkpoint removes it
    assert sorted(x.name for x in (victim / "checkpoints").iterdir()) == ["best.pt", "last.pt", "replay-112.pt"]
    assert (victim / ".hydra" / "config.yaml").read_text() == (ref / ".hydra" / "config.yaml").read_text()
    # each later invocation in this directory (the resume, and a refused resume=true) kept its own config files
    assert len([d for d in (victim / ".hydra").iterdir() if d.is_dir()]) == (1 if mode == "resume=true" else 2)


def test_same_seed_same_metrics_and_another_seed_differs(tmp_path):
    procs = {name: start(tmp_path / name, *extra) for name, extra in
             (("a", ()), ("b", ()), ("c", ("seed=1",)))}
    for name, p in procs.items():
        assert p.wait(timeout=300) == 0, (name, p.stderr.read()[-2000:])
    a, b, c = (rows(tmp_path / n / "metrics.csv") for n in "abc")
    assert len(a) == 14 and a == b
    assert [r["reward"] for r in a] != [r["reward"] for r in c]


def test_resume_without_a_buffer_file_rewarms(tmp_path):
    from smaddpg_trl.train import run

    from .helpers import cfg

    base = ("scenario=planning", "scenario.n_agents=2", "trainer.checkpoint_buffer=false")
    run(cfg(*base), tmp_path)
    assert not list((tmp_path / "checkpoints").glob("replay-*"))
    row = run(cfg(*base, "trainer.episodes=24", "resume=true"), tmp_path)
    assert row["episode"] == 24
    # the buffer restarts empty: 48 frames a round < 64 of warm-up, so the resumed round made no update
    updates = [int(r["updates"]) for r in rows(tmp_path / "metrics.csv")]
    assert updates[1] > 0 and updates[2] == updates[1]


def test_nan_stops_the_run_and_keeps_the_last_good_checkpoint(tmp_path):
    run = tmp_path / "run"
    # rewards x 1e38 overflow float32 at the first update (round 2, after 64 warm-up frames)
    p = run_module("smaddpg_trl.train", *TINY, "scenario=planning", "scenario.n_agents=2", "algo=ddpg",
                   "algo.reward_scale=1e38", "trainer.episodes=40", f"hydra.run.dir={run}", cwd=tmp_path)
    assert p.returncode == 3, p.stderr[-1500:]
    assert "non-finite" in p.stderr and "last good checkpoint" in p.stderr and "Traceback" not in p.stderr
    state = load_checkpoint(run / "checkpoints" / "last.pt", "cpu")
    assert state["episode"] == 8  # the round before the NaN; nothing after it was checkpointed
    assert all(t.isfinite().all() for t in state["sides"]["algo"]["learners"]["agents"]["loss"].values())
    assert [int(r["episode"]) for r in rows(run / "metrics.csv")] == [8]  # it diverged inside round 2


def test_an_interrupted_save_leaves_the_old_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "last.pt"
    save_atomic({"episode": 8}, path)

    def broken(obj, f):
        f.write(b"half a checkpoint")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", broken)
    with pytest.raises(OSError):
        save_atomic({"episode": 16}, path)
    monkeypatch.undo()
    assert load_checkpoint(path, "cpu") == {"episode": 8}
    assert [x.name for x in tmp_path.iterdir()] == ["last.pt"]


def test_a_crash_between_the_buffer_file_and_last_pt_keeps_a_consistent_pair(tmp_path, monkeypatch):
    import smaddpg_trl.checkpoint as checkpoint_mod
    from smaddpg_trl.trainer import Trainer

    from .helpers import cfg

    c = cfg("scenario=planning", "scenario.n_agents=2")
    tr = Trainer(c, tmp_path)
    tr.run_round()
    tr.episode = 8
    tr.checkpoint("last.pt", replay=True)
    tr.run_round()
    tr.episode = 16
    real = checkpoint_mod.save_atomic

    def dies_on_last_pt(obj, path):
        if path.name == "last.pt":
            raise KeyboardInterrupt  # the process dies here: replay-16.pt is written, last.pt is not
        real(obj, path)

    monkeypatch.setattr(checkpoint_mod, "save_atomic", dies_on_last_pt)
    with pytest.raises(KeyboardInterrupt):
        tr.checkpoint("last.pt", replay=True)
    monkeypatch.undo()
    ck = tmp_path / "checkpoints"
    assert sorted(p.name for p in ck.iterdir()) == ["last.pt", "replay-16.pt", "replay-8.pt"]
    state = load_checkpoint(ck / "last.pt", "cpu")
    assert state["episode"] == 8 and state["replay"] == "replay-8.pt"  # the old pair is intact
    fresh = Trainer(c, tmp_path)
    fresh.load_state_dict(state)
    assert fresh.load_replay(ck / "last.pt", state) and len(fresh.sides["algo"].rb) == 48
    fresh.checkpoint("last.pt", replay=True)  # the next checkpoint clears the orphan
    assert sorted(p.name for p in ck.iterdir()) == ["last.pt", "replay-8.pt"]
