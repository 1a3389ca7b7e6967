"""The "numbers unchanged" budget: short trainings in this tree and in another checkout, from the same seed, must
write the same ``metrics.csv`` and ``eval.json`` (timing columns aside). Exit 1 where any run differs.

    python benchmarks/same_numbers.py --against <checkout> [--episodes 256] [--only deception,planning]

Each run is ``python -m smaddpg_trl.train <its overrides> seed=0`` on one thread, with ``PYTHONPATH`` set to the
tree it measures; the runs cover every algorithm, both adversaries, the three scenarios, the collision-free flight
recipe, a scale schedule and the eager `DDPGLoss` backend.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
RUNS = {
    "deception": "scenario=deception algo=smaddpg adversary_algo=ddpg",
    "deception_ddpg": "scenario=deception algo=ddpg adversary_algo=smaddpg",
    "deception_maddpg": "scenario=deception algo=maddpg adversary_algo=ddpg",
    "communication": "scenario=communication algo=smaddpg",
    "communication_maddpg": "scenario=communication algo=maddpg",
    "planning": "scenario=planning algo=smaddpg",
    "collision_free": "scenario=planning algo=smaddpg flight=collision_free",
    "schedule": "scenario=deception algo=smaddpg schedule=alternate_6_12",
    "torchrl_loss": "scenario=deception algo=ddpg algo.backend=torchrl adversary_algo.backend=torchrl",
}
TIMING = {"fps", "wall_s"}  # and every time_* column


def run(tree: Path, overrides: str, episodes: int, out: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(tree), "WANDB_MODE": "disabled", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "smaddpg_trl.train", *overrides.split(), "seed=0", f"trainer.episodes={episodes}",
           "trainer.eval_episodes=64", "trainer.threads=1", "trainer.progress=false", "logger=csv",
           f"hydra.run.dir={out}"]
    r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=False)
    if r.returncode:
        raise RuntimeError(f"{tree}: {' '.join(cmd)} failed:\n{r.stderr[-3000:]}")


def numbers(d: Path) -> tuple[list[dict], dict]:
    with open(d / "metrics.csv") as f:
        rows = [{k: v for k, v in row.items() if k not in TIMING and not k.startswith("time_")}
                for row in csv.DictReader(f)]
    ev = json.loads((d / "eval.json").read_text())
    return rows, {k: v for k, v in ev.items() if k != "run_dir" and not k.endswith("_s") and k not in TIMING}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--against", required=True, type=Path, help="the other checkout (e.g. the commit before a change)")
    p.add_argument("--episodes", type=int, default=256)
    p.add_argument("--only", default=",".join(RUNS), help=f"runs, comma-separated, of {list(RUNS)}")
    a = p.parse_args(argv)
    names = [x for x in a.only.split(",") if x]
    if set(names) - set(RUNS):
        p.error(f"--only takes {list(RUNS)}, got {a.only!r}")
    failed = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            outs = {}
            for side, tree in (("here", HERE), ("against", a.against.resolve())):
                outs[side] = Path(tmp) / side / name
                run(tree, RUNS[name], a.episodes, outs[side])
            same = numbers(outs["here"]) == numbers(outs["against"])
            print(f"{name:<22} {'same' if same else 'DIFFERENT'}  ({RUNS[name]})", flush=True)
            if not same:
                failed.append(name)
    print(f"\nnumbers unchanged: {'yes' if not failed else 'NO: ' + ', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
