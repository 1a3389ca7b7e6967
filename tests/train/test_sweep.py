"""Sweeps: multirun jobs in their own directories (basic and joblib launchers), the Slurm launcher config,
resume=auto for requeued jobs, and the aggregate table and figure."""

from __future__ import annotations

import csv
import json
import math

from hydra import compose, initialize_config_dir

from smaddpg_trl.aggregate import aggregate
from smaddpg_trl.stats import interval, mean_ci

from .helpers import CONF, TINY, cfg, cli_env, run_module

SWEEP = [o for o in TINY if not o.startswith("trainer.episodes")] + ["trainer.episodes=8", "scenario.n_agents=2",
                                                                       "trainer.eval_episodes=40"]


def jobs(root):
    return sorted(p.parent for p in root.rglob("metrics.csv"))


def test_multirun_runs_each_job_in_its_own_directory_and_aggregates(tmp_path):
    sweep = tmp_path / "multirun"
    p = run_module("smaddpg_trl.train", "-m", "seed=0,1", "algo=smaddpg,ddpg", *SWEEP, f"hydra.sweep.dir={sweep}",
                   cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    dirs = jobs(sweep)
    ov = [(d / ".hydra" / "overrides.yaml").read_text() for d in dirs]
    assert len(dirs) == 4 and len({(a, sd) for o in ov for a in ("ddpg", "smaddpg") for sd in "01"
                                   if f"- algo={a}\n" in o and f"- seed={sd}\n" in o}) == 4  # a directory a job
    assert all(len(d.name.encode()) <= 200 for d in dirs)  # these overrides pass 255 bytes: hashed
    assert len(dirs) == 4 and all((d / "eval.json").exists() and (d / "checkpoints" / "last.pt").exists()
                                  for d in dirs)

    a = run_module("smaddpg_trl.aggregate", str(sweep))
    assert a.returncode == 0, a.stderr[-2000:]
    assert (sweep / "aggregate.md").read_text() in a.stdout and (sweep / "aggregate.png").stat().st_size > 0
    rows = {r["configuration"]: r for r in csv.DictReader(open(sweep / "aggregate.csv"))}
    assert sorted(rows) == ["algo=ddpg", "algo=smaddpg"]
    for algo, row in rows.items():
        evals = [json.loads((d / "eval.json").read_text()) for d in dirs if f"{algo}," in d.name]
        m, h = mean_ci([e["success"] for e in evals])  # the table is the seeds' eval.json, nothing else
        assert row["n"] == "2" and row["seeds"] == "0 1" and row["source"] == "eval"
        assert math.isclose(float(row["success"]), m) and (math.isnan(h) or math.isclose(float(row["success_ci95"]), h))


def test_job_directory_names():
    from smaddpg_trl.train import job_dirname

    assert job_dirname("algo=ddpg,seed=1") == "algo=ddpg,seed=1"
    long = ",".join(f"algo.key{i}={i}" for i in range(30))
    a, b = job_dirname(long), job_dirname(long + "1")
    assert a != b and len(a.encode()) <= 200 and a.startswith("algo.key0=0,")


def test_a_two_job_joblib_sweep_runs(tmp_path):
    sweep = tmp_path / "multirun"
    p = run_module("smaddpg_trl.train", "-m", "hydra/launcher=local", "seed=0,1", *SWEEP, f"hydra.sweep.dir={sweep}",
                   cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "Joblib.Parallel(n_jobs=2" in p.stderr + p.stdout
    dirs = jobs(sweep)
    assert sorted("- seed=0" in (d / ".hydra" / "overrides.yaml").read_text() for d in dirs) == [False, True]
    assert all(len(list(csv.DictReader(open(d / "metrics.csv")))) == 1 for d in dirs)


def test_a_two_job_submitit_sweep_runs_through_the_slurm_launchers_code_path(tmp_path):
    # no Slurm here: submitit's local executor pickles and runs each job in a fresh process, as on a cluster
    sweep = tmp_path / "multirun"
    p = run_module("smaddpg_trl.train", "-m", "hydra/launcher=submitit_local", "seed=0,1", *SWEEP,
                   f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    dirs = jobs(sweep)
    assert len(dirs) == 2 and all((d / "eval.json").exists() for d in dirs)
    assert list(sweep.glob(".submitit/*"))  # submitit's job folders (pickled jobs, logs)


def test_the_slurm_launcher_config_composes():
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        c = compose("config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    lc = c.hydra.launcher
    assert lc._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert lc.max_num_timeout == 3 and lc.cpus_per_task == 2 and lc.timeout_min == 120
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher  # installed, importable

    assert SlurmLauncher.__name__ == lc._target_.rsplit(".", 1)[1]


def test_resume_auto_starts_fresh_then_continues(tmp_path):
    from smaddpg_trl.train import run

    base = ("scenario=planning", "scenario.n_agents=2", "resume=auto", "trainer.eval_episodes=0")
    run(cfg(*base), tmp_path)  # no checkpoint here: a fresh start
    row = run(cfg(*base, "trainer.episodes=24"), tmp_path)  # the requeued job: continues
    assert row["episode"] == 24
    assert [int(r["episode"]) for r in csv.DictReader(open(tmp_path / "metrics.csv"))] == [8, 16, 24]


def test_aggregate_falls_back_to_the_last_training_rows(tmp_path):
    for label, seed, success in (("algo=ddpg", 0, [0.0, 0.2, 0.4]), ("algo=ddpg", 1, [0.0, 0.1, 0.6]),
                                 ("algo=smaddpg", 0, [0.1, 0.5, 0.9])):
        d = tmp_path / f"{label},seed={seed}"
        (d / ".hydra").mkdir(parents=True)
        (d / ".hydra" / "overrides.yaml").write_text(f"- {label}\n- seed={seed}\n- trainer.episodes=24\n")
        with open(d / "metrics.csv", "w") as f:
            f.write("episode,reward,success\n" + "".join(f"{8 * (i + 1)},{-i},{s}\n" for i, s in enumerate(success)))
    res = aggregate(tmp_path, tail=0.5)  # the last 2 of 3 rows
    rows = {r["configuration"]: r for r in res["rows"]}
    assert rows["algo=ddpg"]["source"] == "train" and rows["algo=ddpg"]["n"] == 2
    m, h = mean_ci([(0.2 + 0.4) / 2, (0.1 + 0.6) / 2])
    assert math.isclose(rows["algo=ddpg"]["success"], m) and math.isclose(rows["algo=ddpg"]["success_ci95"], h)
    assert math.isclose(rows["algo=smaddpg"]["success"], 0.7) and math.isnan(rows["algo=smaddpg"]["success_ci95"])
    assert "common to every job: `trainer.episodes=24`" in res["markdown"]


def test_the_sweep_table_reads_the_scenarios_declared_rates():
    from smaddpg_trl.aggregate import markdown, tabled

    assert tabled() == {"success": "success", "adv_success": "adv. success", "reward": None}
    row = {"configuration": "algo=ddpg", "seeds": "0 1", "source": "eval"}
    for k, m in (("success", 0.5), ("adv_success", 0.25), ("reward", -1.0)):
        row.update({k: m, f"{k}_ci95": 0.1, f"{k}_lo": m - 0.1, f"{k}_hi": m + 0.1})
    lines = markdown(["success", "adv_success", "reward"], [row], 0.1).splitlines()
    assert lines[0] == "| configuration | seeds | success % | adv. success % | reward | from |"
    assert lines[2] == "| `algo=ddpg` | 0 1 | 50.0 [40.0, 60.0] | 25.0 [15.0, 35.0] | -1.00 ± 0.10 | eval.json |"


def test_the_curves_shade_each_runs_own_scale_schedule(tmp_path):
    """The stretches come from the run's config through `Schedule.switches`, exact where a round of envs straddles
    a switch (its ``n_agents`` row is a mean of the two N); a fixed schedule has one stretch."""
    from smaddpg_trl.aggregate import find_runs

    for name, sched in (("alt", "{name: alternate_6_12, phases: [[6, 300], [12, 300]], cycle: true}"),
                        ("fixed", "{name: fixed, phases: [], cycle: true}")):
        job = tmp_path / name
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "config.yaml").write_text(f"seed: 3\nscenario: {{n_agents: 6}}\nschedule: {sched}\n")
        (job / "metrics.csv").write_text("episode,n_agents,success\n320,7.5,0.1\n640,11.0,0.2\n704,6.0,0.3\n")
    runs, skipped = find_runs(tmp_path)
    alt, fixed = sorted(runs, key=lambda r: len(r.phases), reverse=True)
    assert not skipped and alt.seed == fixed.seed == 3
    assert alt.phases == [(0, 300, 6), (300, 600, 12), (600, 704, 6)]
    assert fixed.phases == [(0, 704, 6)]


def test_mean_ci_is_students_t():
    m, h = mean_ci([0.8, 0.9, 1.0])
    assert math.isclose(m, 0.9) and math.isclose(h, 4.302652729911275 * 0.1 / math.sqrt(3))


def test_a_rate_interval_stays_inside_0_1():
    """2 seeds at 0% and 37.5%: t's factor 12.7 makes the half-width 238 points; the bounds are clipped."""
    m, h = mean_ci([0.0, 0.375])
    assert math.isclose(m, 0.1875) and math.isclose(h, 12.706204736174698 * 0.375 / math.sqrt(2) / math.sqrt(2))
    assert interval([0.0, 0.375], rate=True) == (m, 0.0, 1.0)
    m, lo, hi = interval([0.9, 0.95, 1.0], rate=True)
    assert math.isclose(lo, 0.95 - 4.302652729911275 * 0.05 / math.sqrt(3)) and hi == 1.0
    m, lo, hi = interval([-3.0, 5.0])  # not a rate: not clipped
    t1 = 12.706204736174698
    assert m == 1.0 and math.isclose(lo, 1.0 - t1 * 4) and math.isclose(hi, 1.0 + t1 * 4)


def test_aggregate_bad_input(tmp_path):
    p = run_module("smaddpg_trl.aggregate", str(tmp_path / "nope"))
    assert p.returncode == 2 and "is not a directory" in p.stderr and "Traceback" not in p.stderr
    p = run_module("smaddpg_trl.aggregate", str(tmp_path))
    assert p.returncode == 2 and "no runs under" in p.stderr


def test_a_killed_sweep_rerun_with_resume_auto_continues_each_job_in_its_directory(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    sweep = tmp_path / "multirun"
    tiny = [o for o in TINY if not o.startswith(("+scenario.world.max_steps", "trainer.episodes"))]
    args = [sys.executable, "-m", "smaddpg_trl.train", "-m", "seed=0,1", *tiny, "scenario=planning",
            "scenario.n_agents=2", "trainer.episodes=64", "+scenario.world.max_steps=12", "trainer.eval_episodes=0",
            f"hydra.sweep.dir={sweep}"]
    p = subprocess.Popen(args, cwd=tmp_path, env=cli_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    t0 = time.time()
    while not any(len(open(m).readlines()) >= 3 for m in sweep.rglob("metrics.csv")):  # job 0, past a checkpoint
        assert p.poll() is None and time.time() - t0 < 240, p.stderr.read()[-1500:] if p.poll() is not None else ""
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert len(jobs(sweep)) == 1  # killed inside job 0; job 1 never started
    done = run_module("smaddpg_trl.train", *args[3:], "resume=auto", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    dirs = jobs(sweep)
    assert len(dirs) == 2 and "resume" not in "".join(d.name for d in dirs)
    for d in dirs:
        assert [int(r["episode"]) for r in csv.DictReader(open(d / "metrics.csv"))] == list(range(8, 65, 8))
