"""Issue 10: the update section of a training round against the same update called alone on the same buffer, in one
process (SMADDPG, deception, `bench`'s pins; extra overrides as arguments).

    python experiments/update_in_loop.py trainer.compile_env=true
"""

import sys
import tempfile
import time

import torch

from smaddpg_trl.bench import _train_cfg, pinned
from smaddpg_trl.trainer import Trainer

torch.manual_seed(0)
cfg = _train_cfg([*pinned("smaddpg"), "scenario=deception", "algo=smaddpg", "trainer.progress=false", *sys.argv[1:]])
tr = Trainer(cfg, tempfile.mkdtemp())
for _ in range(3):
    tr.run_round()


def alone(n: int = 40) -> float:
    t = time.perf_counter()
    for _ in range(n):
        tr.update()
    return (time.perf_counter() - t) / n * 1e3


for _ in range(3):
    r = tr.run_round()
    per = {k: v / tr.S * 1e3 for k, v in r["time"].items()}
    print(f"in a round: update {per['update']:.1f} ms / env step (act {per['act']:.1f} env {per['env']:.1f} store "
          f"{per['store']:.1f}); alone {alone():.1f} ms", flush=True)
