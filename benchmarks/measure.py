"""One measurement, printed as a JSON object on the last line (what `paired.py` and `vmas.py` read).

    python benchmarks/measure.py env [--scenario deception] [--batch 1024] [--agents 6] [--compile]
    python benchmarks/measure.py ratio [--agents 48] [--batch 1024] [--blocks 9] [--compile]
    python benchmarks/measure.py train [--algo smaddpg] [--agents 6] [--rounds 3] [--eager-env]

``env``: agent-steps/s of one env (`bench.measure_env`). ``ratio``: deception's step at N = ``--agents`` over the
N = 6 step in paired blocks in one process, the reset layout (`bench.env_ratio`). ``train``: training frames/s on
deception, the pinned work (`bench.bench_train`). The code is this tree's; the package is whichever smaddpg_trl
imports (``PYTHONPATH``).
"""

from __future__ import annotations

import argparse
import json

from common import bench


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["env", "ratio", "train"])
    p.add_argument("--scenario", default="deception", help="env")
    p.add_argument("--batch", type=int, default=1024, help="env, ratio: num_envs")
    p.add_argument("--agents", type=int, default=None, help="N (env, train: 6; ratio: 48)")
    p.add_argument("--compile", action="store_true", help="env, ratio: the step through torch.compile")
    p.add_argument("--blocks", type=int, default=9, help="ratio: paired blocks")
    p.add_argument("--algo", default="smaddpg", help="train")
    p.add_argument("--rounds", type=int, default=3, help="train: timed rounds")
    p.add_argument("--eager-env", action="store_true", help="train: the env step eager (default: compiled)")
    p.add_argument("--device", default="cpu", help="env, ratio")
    a = p.parse_args(argv)
    if a.what == "env":
        r = bench.measure_env(a.scenario, a.batch, a.agents or 6, a.compile, device=a.device)
        out = {"rate": r["rate"], "step_ms": r["step_ms"]}
    elif a.what == "ratio":
        rows = bench.env_ratio((a.agents or 48,), (a.compile,), blocks=a.blocks, B=a.batch, device=a.device,
                               layouts=("reset",))
        out = {"ratio": rows[0]["ratio"], "ms": rows[0]["ms"], "ms6": rows[0]["ms6"]}
    else:
        fps = bench.bench_train([a.algo], [a.agents or 6], a.rounds, (not a.eager_env,))
        out = {"fps": next(iter(fps.values()))}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
