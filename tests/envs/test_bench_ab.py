"""`python -m smaddpg_trl.bench env-ab`: this tree's env step against a git revision's, in one process."""

import shutil
import subprocess
from pathlib import Path

import pytest
import torch

from smaddpg_trl import bench

ROOT = Path(__file__).resolve().parents[2]
HAS_GIT = shutil.which("git") is not None and (ROOT / ".git").exists()


@pytest.mark.skipif(not HAS_GIT, reason="needs the git checkout")
def test_env_ab_against_head_compares_the_same_step(capsys):
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
    rows = bench.bench_env_ab(head.stdout.strip(), "deception", 8, 3, (False,), blocks=2, steps=2)
    assert len(rows) == 1 and rows[0]["compile"] is False
    r = rows[0]
    assert r["old_ms"] > 0 and r["new_ms"] > 0 and r["ratio"] > 0 and r["q1"] <= r["q3"]
    # HEAD's envs package and the tree's (the same code unless the tree has uncommitted env changes) step the same
    # world from the same seed and actions: the outputs agree after the warm-up
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "smaddpg_trl/envs"],
                           capture_output=True, text=True, check=True).stdout.strip()
    if not dirty:
        assert r["max_diff"] == 0.0
    out = capsys.readouterr().out
    assert "new / old (paired median)" in out and "| no |" in out


@pytest.mark.skipif(not HAS_GIT, reason="needs the git checkout")
def test_env_ab_refuses_an_unknown_revision(capsys):
    assert bench.main(["env-ab", "--against", "no-such-revision-xyz", "--batch", "4"]) == 2
    err = capsys.readouterr().err
    assert "--against" in err and "no-such-revision-xyz" in err and "Traceback" not in err


def test_env_ab_needs_a_revision():
    with pytest.raises(SystemExit) as e:
        bench.main(["env-ab"])
    assert e.value.code == 2


def test_env_ratio_pairs_each_n_with_the_n6_step_beside_it(capsys):
    rows = bench.bench_env_ratio((8,), (False,), blocks=2, B=8)
    assert [(r["layout"], r["N"]) for r in rows] == [("reset", 8), ("clustered", 8)]
    for r in rows:
        assert r["ms"] > 0 and r["ms6"] > 0 and r["q1"] <= r["ratio"] <= r["q3"]
    assert "paired blocks in one process" in capsys.readouterr().out


def test_every_clustered_step_starts_from_the_same_state():
    from smaddpg_trl.envs import make_env

    env = make_env("deception", num_envs=4, n_agents=5, max_agents=5, seed=0)
    td, act = env.reset(), env.full_action_spec.rand()
    restore = bench.clustered_restorer(env)
    outs = []
    for _ in range(2):
        restore()
        outs.append(env.step(td.clone().update(act))["next"])
    for key in [("agents", "position"), ("agents", "observation"), ("adversary", "observation")]:
        assert torch.equal(outs[0][key], outs[1][key])
    # the layout is the crowded one: some UAV is within contact reach of another
    assert bool((env.world.gap[:, : env.world.U] < 1.0).any())


@pytest.mark.parametrize("what", ["env", "env-ab"])
@pytest.mark.parametrize("device", ["bogus", "cuda:99"])
def test_bench_refuses_a_device_it_cannot_use(what, device, capsys):
    with pytest.raises(SystemExit) as e:
        bench.main([what, "--device", device, "--against", "HEAD"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--device" in err and repr(device) in err and "allowed here: cpu" in err and "Traceback" not in err


def test_device_names_the_bench_accepts():
    assert bench.device_unavailable("cpu") is None
    cuda = bench.device_unavailable("cuda")
    assert cuda is None if torch.cuda.is_available() else "not available" in cuda
    assert "not a device name" in bench.device_unavailable("gpu0")


@pytest.mark.parametrize("device", ["cpu", *(["cuda"] if torch.cuda.is_available() else [])])
def test_measure_env_reports_the_device_and_its_memory(device):
    r = bench.measure_env("deception", 16, 3, False, min_time=0.01, device=device)
    assert r["device"] == device and r["agents"] == 4 and r["step_ms"] > 0 and r["rate"] > 0
    assert r["rate"] == pytest.approx(16 * 4 / (r["step_ms"] / 1e3))
    if device == "cuda":  # the GPU's own peak allocation, which holds at least the world's positions
        assert r["peak_mb"] > 0
