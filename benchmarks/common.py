"""What the benchmarks share. They reach smaddpg_trl through its public API only, and measure with this tree's
``smaddpg_trl/bench.py`` loaded by path (`bench`), so one benchmark runs the same code against this tree or another
checkout (``PYTHONPATH=<tree>``: `paired.py`)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parents[1]
SIDES = ("algo", "adversary_algo")


def _load_bench():
    spec = importlib.util.spec_from_file_location("smaddpg_bench_here", HERE / "smaddpg_trl" / "bench.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


bench = _load_bench()
threads, train_config, pinned = bench.threads, bench.train_config, bench.pinned


def paired(new: list[float], old: list[float]) -> tuple[float, float, float]:
    """Median and quartiles (linear interpolation) of the block-by-block ratios new / old."""
    q1, med, q3 = np.percentile([n / o for n, o in zip(new, old)], [25, 50, 75]).tolist()
    return med, q1, q3


def backend(kind: str) -> list[str]:
    """Overrides that compute every learner's losses with ``kind``: ``compiled`` (the fused losses through
    torch.compile), ``fused`` (eager) or ``torchrl`` (`DDPGLoss`). Spelled ``algo.backend`` where the config has it,
    ``algo.fused`` / ``algo.compile`` in a checkout from before it."""
    from dataclasses import fields

    from smaddpg_trl.algos.base import AlgoConfig

    if "backend" in {f.name for f in fields(AlgoConfig)}:
        return [f"{s}.backend={kind}" for s in SIDES]
    fused, compile = {"compiled": ("true", "true"), "fused": ("true", "false"), "torchrl": ("false", "false")}[kind]
    return [f"{s}.{k}" for s in SIDES for k in (f"fused={fused}", f"compile={compile}")]


def clustered_points(world, gen):
    """Positions [3, E, B] of every body in one of three tight balls per env (4 m spread): a crowded layout (the
    env tests; ``measure.py ratio --layout clustered``)."""
    lo, span = (world.center - world.half).view(3, 1, 1), (2 * world.half).view(3, 1, 1)
    c = lo + span * torch.rand(3, 3, world.B, generator=gen)  # three centres per env
    pick = torch.randint(0, 3, (world.E, world.B), generator=gen)
    return torch.gather(c, 1, pick.unsqueeze(0).expand(3, -1, -1)) + 4.0 * torch.randn(world.p.shape, generator=gen)
