"""What the benchmarks share. They reach smaddpg_trl through its public API only, and measure with this tree's
``smaddpg_trl/bench.py`` loaded by path (`bench`), so one benchmark runs the same code against this tree or another
checkout (``PYTHONPATH=<tree>``: `paired.py`)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
SIDES = ("algo", "adversary_algo")


def _load_bench():
    spec = importlib.util.spec_from_file_location("smaddpg_bench_here", HERE / "smaddpg_trl" / "bench.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


bench = _load_bench()
threads, train_config, pinned = bench.threads, bench.train_config, bench.pinned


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
