from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir

from smaddpg_trl.config import register_configs
from smaddpg_trl.metrics import SECTIONS

TIMING_COLUMNS = ("fps", "wall_s") + tuple(f"time_{s}" for s in SECTIONS)  # they measure the machine, not the run
CONF = str(Path(__file__).resolve().parents[2] / "conf")
register_configs()

TINY = ["trainer.episodes=16", "trainer.num_envs=8", "trainer.warmup_frames=64", "trainer.progress=false",
        "trainer.checkpoint_every=8", "algo.batch_size=64", "adversary_algo.batch_size=64", "algo.buffer_size=4096",
        "adversary_algo.buffer_size=4096", "+scenario.world.n_obstacles=1", "+scenario.world.max_steps=6"]


def cfg(*overrides: str, tiny: bool = True):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("config", overrides=(TINY if tiny else []) + list(overrides))


def cli_env(**extra: str) -> dict[str, str]:
    """The environment of a CLI subprocess: W&B off, headless matplotlib, no Hydra traceback."""
    return {**os.environ, "WANDB_MODE": "disabled", "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0", **extra}


def run_module(module: str, *args: str, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, cwd=cwd,
                          env=cli_env(), timeout=timeout)


class _CliServer:
    """This worker's ``tests/cli_server.py`` (started on first use, restarted after a timeout)."""

    proc: subprocess.Popen | None = None

    @classmethod
    def run(cls, module: str, args: tuple[str, ...], cwd, timeout: float) -> subprocess.CompletedProcess:
        import json
        import select
        import signal
        import tempfile

        if cls.proc is None or cls.proc.poll() is not None:
            root = Path(__file__).resolve().parents[2]
            cls.proc = subprocess.Popen([sys.executable, "-m", "tests.cli_server"], cwd=root, env=cli_env(),
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                        start_new_session=True)
            assert json.loads(cls.proc.stdout.readline()) == {"ready": True}
        cwd = str(Path(cwd or os.getcwd()).resolve())
        with tempfile.TemporaryDirectory() as d:
            out, err = Path(d) / "out", Path(d) / "err"
            cls.proc.stdin.write(json.dumps({"module": module, "args": list(args), "cwd": cwd, "env": cli_env(),
                                             "stdout": str(out), "stderr": str(err)}) + "\n")
            cls.proc.stdin.flush()
            if not select.select([cls.proc.stdout], [], [], timeout)[0]:
                os.killpg(cls.proc.pid, signal.SIGKILL)  # the server and its child
                cls.proc.wait()
                cls.proc = None
                raise subprocess.TimeoutExpired([module, *args], timeout)
            rc = json.loads(cls.proc.stdout.readline())["rc"]
            return subprocess.CompletedProcess([module, *args], rc, out.read_text(), err.read_text())


def run_cli(module: str, *args: str, cwd=None, timeout=120) -> subprocess.CompletedProcess:
    """``run_module`` for the bad-input tables: the same entry module, exit code, stdout and stderr, from a child
    forked off a process that has the imports already (``tests/cli_server.py``; ~1 s a case instead of ~10)."""
    if not hasattr(os, "fork"):
        return run_module(module, *args, cwd=cwd, timeout=timeout)
    return _CliServer.run(module, args, cwd, timeout)


def rows(path: Path) -> list[dict]:
    """A run's metrics.csv rows without the timing columns ([] if the file is not there yet)."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]
