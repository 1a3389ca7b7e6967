from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

from hydra import compose, initialize_config_dir

from smaddpg_trl.config import register_configs
from smaddpg_trl.metrics import TIMING_COLUMNS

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


def rows(path: Path) -> list[dict]:
    """A run's metrics.csv rows without the timing columns ([] if the file is not there yet)."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]
