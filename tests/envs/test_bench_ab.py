"""Benchmark tooling: the paired statistics against hand-computed examples, `benchmarks/paired.py`'s alternation,
`benchmarks/measure.py`'s N ratio and the env helpers of `smaddpg_trl.bench`."""

import json
import sys
from pathlib import Path

import pytest
import torch

from smaddpg_trl import bench

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import common  # noqa: E402  (benchmarks/ is not a package)
import measure  # noqa: E402
import paired  # noqa: E402


def test_ratio_statistics_of_hand_computed_examples():
    # ratios 2, 1.5, 1.25, 1, 2 -> sorted 1, 1.25, 1.5, 2, 2; inclusive quartiles sit at positions 1, 2, 3
    new, old = [2, 3, 5, 1, 6], [1, 2, 4, 1, 3]
    assert paired.ratio_stats(new, old) == (1.5, 1.25, 2.0)
    assert common.paired(new, old) == (1.5, 1.25, 2.0)
    # ratios 1, 2, 4, 8: positions 0.75, 1.5, 2.25 -> 1 + 0.75 * 1, 2 + 0.5 * 2, 4 + 0.25 * 4
    assert paired.ratio_stats([1, 2, 4, 8], [1, 1, 1, 1]) == (3.0, 1.75, 5.0)
    # the ratio is taken round by round: a round twice as fast on both sides leaves it at 2
    assert paired.ratio_stats([2, 4, 8], [1, 2, 4]) == (2.0, 2.0, 2.0)
    assert paired.ratio_stats([3.0], [2.0]) == (1.5, 1.5, 1.5)


speed = pytest.mark.speed  # benchmark tooling; the statistics above are plain arithmetic


@speed
def test_paired_alternates_the_trees_and_divides_round_by_round(tmp_path):
    log = tmp_path / "order.log"
    trees = []
    for name, fps in (("here", 6.0), ("there", 3.0)):
        t = tmp_path / name
        t.mkdir()
        (t / "probe.py").write_text(f"import json\nopen({str(log)!r}, 'a').write({name!r} + '\\n')\n"
                                    f"print('warm-up line')\nprint(json.dumps({{'fps': {fps}, 'label': 'x'}}))\n")
        trees.append(t)
    cmd = [sys.executable, "-m", "probe"]
    got = paired.alternate([lambda t=t: paired.run(cmd, {"PYTHONPATH": str(t)}) for t in trees], 3)
    assert log.read_text().split() == ["here", "there", "there", "here", "here", "there"]
    assert paired.summary(*got) == {"fps": (6.0, 3.0, 2.0, 2.0, 2.0)}  # the string value is left out


@speed
def test_paired_refuses_a_directory_that_is_no_checkout(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        paired.main(["--against", str(tmp_path), "--", "python", "-c", "print(1)"])
    assert e.value.code == 2 and "smaddpg_trl/" in capsys.readouterr().err


@speed
def test_env_ratio_pairs_each_n_with_the_n6_step_beside_it(capsys):
    rows = measure.env_ratio((8,), (False,), blocks=2, B=8)
    assert [(r["layout"], r["N"]) for r in rows] == [("reset", 8), ("clustered", 8)]
    assert all(r["ms"] > 0 and r["ms6"] > 0 for r in rows)
    assert "paired blocks in one process" in capsys.readouterr().out


@speed
def test_measure_ratio_prints_one_layouts_ratio_as_its_last_line(capsys):
    measure.main(["ratio", "--agents", "8", "--batch", "8", "--blocks", "2", "--layout", "clustered"])
    out = capsys.readouterr().out
    assert "| eager | clustered | 8 |" in out and "| reset |" not in out
    assert set(json.loads(out.strip().splitlines()[-1])) == {"ratio", "ms", "ms6"}


@speed
def test_every_clustered_step_starts_from_the_same_state():
    from smaddpg_trl.envs import make_env

    env = make_env("deception", num_envs=4, n_agents=5, max_agents=5, seed=0)
    td, act = env.reset(), env.full_action_spec.rand()
    restore = measure.clustered_restorer(env)
    outs = []
    for _ in range(2):
        restore()
        outs.append(env.step(td.clone().update(act))["next"])
    for key in [("agents", "position"), ("agents", "observation"), ("adversary", "observation")]:
        assert torch.equal(outs[0][key], outs[1][key])
    # the layout is the crowded one: some UAV is within contact reach of another
    assert bool((env.world.gap[:, : env.world.U] < 1.0).any())


@speed
@pytest.mark.parametrize("device", ["bogus", "cuda:99"])
def test_bench_refuses_a_device_it_cannot_use(device, capsys):
    with pytest.raises(SystemExit) as e:
        bench.main(["env", "--device", device])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--device" in err and repr(device) in err and "allowed here: cpu" in err and "Traceback" not in err


@speed
@pytest.mark.parametrize("device", ["cpu", *(["cuda"] if torch.cuda.is_available() else [])])
def test_measure_env_reports_the_device_and_its_memory(device):
    r = bench.measure_env("deception", 16, 3, False, min_time=0.01, device=device)
    assert r["device"] == device and r["agents"] == 4 and r["step_ms"] > 0 and r["rate"] > 0
    assert r["rate"] == pytest.approx(16 * 4 / (r["step_ms"] / 1e3))
    if device == "cuda":  # the GPU's own peak allocation, which holds at least the world's positions
        assert r["peak_mb"] > 0
