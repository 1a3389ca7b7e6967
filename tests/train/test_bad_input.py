"""The bad-input table: each mistake gets a short message naming the parameter and what is allowed, a non-zero
exit, no traceback — and the run directory it pointed at is left exactly as it was."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch

from .helpers import TINY, cli_env, run_cli, run_module

RUN = ["scenario=deception", "algo=smaddpg", "scenario.n_agents=3", "scenario.max_agents=6", *TINY]
CPU_ONLY = not torch.cuda.is_available()

CASES = [
    # (extra arguments, what stderr must name)
    (["scenario=nope"],
     "scenario must be one of communication, communication_arrival, deception, deception_mpe, planning, "
     "planning_spread"),
    (["algo=nope"], "algo must be one of ddpg, maddpg, smaddpg"),
    (["adversary_algo=nope"], "adversary_algo must be one of"),
    (["schedule=nope"], "schedule must be one of alternate_6_12, fixed, phases"),
    (["logger=nope"], "logger must be one of csv, wandb"),
    (["flight=nope"], "flight must be one of collision_free, paper"),
    (["scenario.n_agents=0"], "scenario.n_agents must be >= 1"),
    (["scenario.n_agents=8"], "scenario.n_agents must be <= scenario.max_agents (6)"),
    (["schedule=alternate_6_12"], "schedule.phases must be scales <= scenario.max_agents (6)"),
    (["algo.lr=0"], "algo.lr must be > 0"),
    (["algo.lr=-1e-3"], "algo.lr must be > 0"),
    (["algo.lr=abc"], "algo.lr"),
    (["algo.gamma=0"], "algo.gamma must be in (0, 1]"),
    (["algo.gamma=1.5"], "algo.gamma must be in (0, 1]"),
    (["algo.tau=0"], "algo.tau must be in (0, 1]"),
    (["adversary_algo.tau=2"], "adversary_algo.tau must be in (0, 1]"),
    (["algo.batch_size=0"], "algo.batch_size must be > 0"),
    (["algo.backend=fast"], "algo.backend"),
    (["trainer.episodes=0"], "trainer.episodes must be > 0"),
    (["trainer.nope=1"], "nope"),
    (["device=cuda:7" if CPU_ONLY else "device=cuda:99"], "device"),
    (["resume=/nowhere/at/all"], "resume must be true, false, auto or an existing run directory"),
    (["scenario.max_agents=8"], "incompatible configuration: observation sizes"),
    (["algo=ddpg"], "it was trained with algo=smaddpg, this run has algo=ddpg"),
    (["algo.credit=agent"], "algo.credit must be one of slot, episode; got 'agent'"),
    (["algo.memory=newest"], "algo.memory must be one of best, recent, round; got 'newest'"),
    (["algo.rank=nope"], "algo.rank must be one of raw, relative; got 'nope'"),
    (["algo.rank=raw,nope"], "algo.rank must be one of raw, relative; got 'nope'"),
    (["algo=smaddpg", "algo.rank=no.pe"], "Invalid value 'no.pe', expected one of [raw, relative]"),  # the schema's own
    (["logger.mode=sometimes"], "logger.mode must be one of auto, online, offline, disabled; got 'sometimes'"),
    (["adversary_algo=smaddpg"], "adversary_algo.assign_step must be in [0, S_max=6), got 10"),
    (["trainer.num_envs=1"], "trainer.num_envs must have a divisor in [2, algo.start_group=8] for algo=smaddpg"),
    (["flight.algo.teacher_weight=1"], "flight.algo.teacher_weight must be 0 unless flight.teacher is set"),
    (["flight.algo.teacher_intervention_weight=5"],
     "flight.algo.teacher_intervention_weight must be 1 unless teacher_weight > 0"),
    (["flight.teacher=rvo", "flight.algo.teacher_weight=1", "flight.algo.teacher_intervention_weight=0"],
     "flight.algo.teacher_intervention_weight must be > 0, got 0"),
    (["flight.teacher=orca"], "flight.teacher"),
    (["flight.teacher=rvo", "flight.teacher_envs=1.5"], "flight.teacher_envs must be in [0, 1], got 1.5"),
    (["flight.teacher=rvo", "flight.teacher_label=noisy"], "flight.teacher_label"),
    (["flight.adversary_algo.teacher_weight=1"],
     "flight.adversary_algo.teacher_weight must be 0 unless flight.teacher is set"),
    (["flight.teacher=rvo", "flight.teacher_margin=-2"], "flight.teacher_margin must be >= 0 (metres), got -2"),
    (["flight.teacher=rvo", "flight.teacher_horizon=0"], "flight.teacher_horizon must be > 0 (seconds), got 0"),
    (["flight.intervention_cost=5"], "flight.intervention_cost must be 0 unless flight.teacher is set"),
    (["flight.teacher=rvo", "flight.intervention_cost=-1"], "flight.intervention_cost must be >= 0, got -1"),
    (["trainer.num_envs=4", "algo.start_group=8"], "algo.start_group must be >= 2 and a divisor of trainer.num_envs"),
    (["algo.compile=false"], "algo.compile is now algo.backend (auto, fused, compiled or torchrl)"),  # renamed keys
    (["trainer.teacher=rvo"], "trainer.teacher is now flight.teacher"),
    (["adversary_algo.teacher_weight=1"], "adversary_algo.teacher_weight is now flight.adversary_algo.teacher_weight"),
]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("finished") / "run"
    p = run_module("smaddpg_trl.train", *RUN, f"hydra.run.dir={run}", cwd=run.parent)
    assert p.returncode == 0, p.stderr[-2000:]
    return run


def snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def refuse(run: Path, *args: str, needle: str) -> None:
    before = snapshot(run)
    p = run_cli("smaddpg_trl.train", *RUN, f"hydra.run.dir={run}", *args, cwd=run.parent, timeout=120)
    assert p.returncode != 0
    assert needle in p.stderr, p.stderr[-1500:]
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) <= 8, p.stderr
    after = snapshot(run)
    assert {k: after.get(k) for k in before} == before  # nothing already written is overwritten or lost


@pytest.mark.parametrize("args, needle", CASES, ids=[" ".join(a) for a, _ in CASES])
def test_bad_input_names_the_parameter_and_leaves_the_run_untouched(finished_run, tmp_path, args, needle):
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    resume = [] if any(a.startswith("resume=") for a in args) else ["resume=true", "trainer.episodes=24"]
    refuse(run, *resume, *args, needle=needle)


@pytest.mark.parametrize("args", [["scenario=nope"], ["algo.rank=nope"], ["algo.lr=0"], ["algo=ddpg"],
                                  ["flight.teacher_envs=1.5"]])
def test_the_cli_server_answers_as_a_fresh_interpreter_does(finished_run, tmp_path, args):
    """``run_cli`` (a child forked off a process with the imports done, tests/cli_server.py) gives the bad-input
    table the exit code, stdout and stderr of ``python -m smaddpg_trl.train`` in a new interpreter, byte for byte:
    before Hydra (a group choice), in validation, and after loading the run's checkpoint (``algo=ddpg``)."""
    answers = []
    for runner in (run_module, run_cli):
        run = tmp_path / runner.__name__
        shutil.copytree(finished_run, run)
        p = runner("smaddpg_trl.train", *RUN, f"hydra.run.dir={run}", "resume=true", "trainer.episodes=24", *args,
                   cwd=tmp_path, timeout=120)
        answers.append((p.returncode, p.stdout, p.stderr.replace(runner.__name__, "RUN")))
    assert answers[0] == answers[1] and answers[0][0] == 2


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_a_broken_checkpoint_is_refused_and_left_untouched(finished_run, tmp_path, damage):
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    ckpt = run / "checkpoints" / "last.pt"
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2] if damage == "truncated" else b"not a checkpoint" * 100)
    refuse(run, "resume=true", "trainer.episodes=24", needle="cannot be read")


def test_a_crafted_checkpoint_cannot_run_code_on_resume_or_in_evaluate(finished_run, tmp_path):
    """A shared checkpoint whose unpickling would write a file: refused by ``resume=<dir>`` and by
    ``evaluate adversary=<dir>`` in one line, the file not written, the checkpoint left as it is."""
    from tests.test_checkpoint import WritesAFile

    bad = tmp_path / "shared"
    shutil.copytree(finished_run, bad)
    marker = tmp_path / "pwned.txt"
    torch.save({"episode": 8, "payload": WritesAFile(marker)}, bad / "checkpoints" / "last.pt")
    before = snapshot(bad)
    mine = tmp_path / "mine"
    mine.mkdir()
    refuse(mine, f"resume={bad}", "trainer.episodes=24", needle="holds objects a safe load refuses (builtins.exec)")
    ok = tmp_path / "ok"
    shutil.copytree(finished_run, ok)
    p = run_module("smaddpg_trl.evaluate", f"run_dir={ok}", f"adversary={bad}", "episodes=8", "num_envs=8",
                   "out=cross.json")
    assert p.returncode != 0 and "a safe load refuses (builtins.exec)" in p.stderr, p.stderr[-1500:]
    assert "Traceback" not in p.stderr and not (ok / "cross.json").exists()
    assert not marker.exists() and snapshot(bad) == before


def test_a_default_that_clashes_with_the_users_key_adapts(tmp_path):
    """``trainer.num_envs=4``: SMADDPG's default start_group (8) becomes 4, and the run says so."""
    run = tmp_path / "run"
    p = run_module("smaddpg_trl.train", *RUN, "trainer.num_envs=4", "trainer.episodes=8", "trainer.eval_episodes=4",
                   f"hydra.run.dir={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-1500:]
    assert "note: algo.start_group 8 -> 4 (a divisor of trainer.num_envs=4)" in p.stderr
    assert (run / "metrics.csv").exists()


def test_resume_where_no_run_was_checkpointed(tmp_path):
    run = tmp_path / "empty"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    refuse(run, "resume=true", needle="resume: no checkpoint at")
    refuse(run, f"resume={run}", needle="resume: no checkpoint at")


def test_a_second_run_into_a_finished_directory_is_refused(finished_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    refuse(run, needle="pass resume=true to continue it")


def test_hydra_full_error_shows_the_traceback(tmp_path):
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "smaddpg_trl.train", "algo.lr=0", f"hydra.run.dir={tmp_path / 'r'}"],
                       capture_output=True, text=True, env=cli_env(HYDRA_FULL_ERROR="1"), cwd=tmp_path, timeout=120)
    assert p.returncode != 0 and "Traceback" in p.stderr and "algo.lr must be > 0" in p.stderr
