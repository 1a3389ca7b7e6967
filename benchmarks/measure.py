"""One measurement, printed as a JSON object on the last line (what `paired.py` and `vmas.py` read).

    python benchmarks/measure.py env [--scenario deception] [--batch 1024] [--agents 6] [--compile]
    python benchmarks/measure.py ratio [--agents 48] [--batch 1024] [--blocks 9] [--compile] [--layout clustered]
    python benchmarks/measure.py train [--algo smaddpg] [--agents 6] [--rounds 3] [--eager-env]

``env``: agent-steps/s of one env (`bench.measure_env`). ``ratio``: deception's step at N = ``--agents`` over the
N = 6 step in paired blocks in one process (`env_ratio`), from the reset layout or the clustered one. ``train``:
training frames/s on deception, the pinned work (`bench.bench_train`). The code is this tree's; the package is
whichever smaddpg_trl imports (``PYTHONPATH``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch
from common import bench, clustered_points, paired


def clustered_restorer(env):
    """Put ``env``'s world in the clustered layout and return a function that restores it (contacts spread a
    cluster within a few steps, so every timed step starts from it)."""
    w = env.world
    gen = torch.Generator(device="cpu").manual_seed(0)
    w.p = clustered_points(w, gen).to(w.p)
    w.v = torch.randn(w.v.shape, generator=gen).to(w.v)
    w.geometry()
    p0, v0 = w.p.clone(), w.v.clone()

    def restore() -> None:
        w.p, w.v = p0.clone(), v0.clone()
        w.geometry(visibility=False)

    return restore


def env_ratio(ns: tuple[int, ...], modes: tuple[bool, ...], blocks: int = 9, B: int = 1024, device: str = "cpu",
              layouts: tuple[str, ...] = ("reset", "clustered")) -> list[dict]:
    """Deception's step at each N of ``ns`` against N = 6 in one process: the envs stepped in alternating blocks
    (each block's first step untimed), each block's median over the N = 6 block beside it."""
    from smaddpg_trl.envs import make_env

    torch.set_num_threads(bench.threads())
    cuda = torch.device(device).type == "cuda"
    sync = (lambda: torch.cuda.synchronize(device)) if cuda else (lambda: None)  # a CUDA step is queued on return
    reps = {6: 12, 12: 8, 24: 4, 48: 3}  # timed steps per block
    print(f"\n# step cost against N, deception, B = {B}, {bench.device_label(device)}: {blocks} paired blocks in one "
          "process\n\n| step | layout | N | ms/step | N = 6 ms/step | ratio to N = 6 (median, quartiles) | N vs 6 |")
    print("|---|---|---:|---:|---:|---|---:|")
    rows = []
    for comp in modes:
        for layout in layouts:
            envs = {}
            for n in (6, *ns):
                env = make_env("deception", num_envs=B, n_agents=n, max_agents=n, compile=comp, seed=0, device=device)
                td, act = env.reset(), env.full_action_spec.rand()
                for _ in range(3):  # warm-up (and compilation)
                    td = env.step(td.update(act))["next"]
                envs[n] = [env, td, act, clustered_restorer(env) if layout == "clustered" else None]
            times: dict = {n: [] for n in envs}
            for blk in range(blocks):
                for n in (list(envs) if blk % 2 else list(envs)[::-1]):
                    st, ts = envs[n], []
                    for i in range(1 + reps.get(n, 1)):
                        if st[3] is not None:
                            st[3]()
                        sync()
                        t0 = time.perf_counter()
                        st[1] = st[0].step(st[1].update(st[2]))["next"]
                        sync()
                        if i:
                            ts.append(time.perf_counter() - t0)
                    times[n].append(statistics.median(ts))
            for n in ns:
                ratio, q1, q3 = paired(times[n], times[6])
                row = {"compile": comp, "layout": layout, "N": n, "ms": 1000 * statistics.median(times[n]),
                       "ms6": 1000 * statistics.median(times[6]), "ratio": ratio, "q1": q1, "q3": q3}
                rows.append(row)
                print(f"| {'compiled' if comp else 'eager'} | {layout} | {n} | {row['ms']:.1f} | {row['ms6']:.2f} "
                      f"| **{ratio:.1f}x** ({q1:.1f}–{q3:.1f}) | {n / 6:.1f}x |")
            del envs
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["env", "ratio", "train"])
    p.add_argument("--scenario", default="deception", help="env")
    p.add_argument("--batch", type=int, default=1024, help="env, ratio: num_envs")
    p.add_argument("--agents", type=int, default=None, help="N (env, train: 6; ratio: 48)")
    p.add_argument("--compile", action="store_true", help="env, ratio: the step through torch.compile")
    p.add_argument("--blocks", type=int, default=9, help="ratio: paired blocks")
    p.add_argument("--layout", choices=["reset", "clustered"], default="reset",
                   help="ratio: every timed step from the reset layout or from the clustered one (crowded contacts)")
    p.add_argument("--algo", default="smaddpg", help="train")
    p.add_argument("--rounds", type=int, default=3, help="train: timed rounds")
    p.add_argument("--eager-env", action="store_true", help="train: the env step eager (default: compiled)")
    p.add_argument("--device", default="cpu", help="env, ratio")
    a = p.parse_args(argv)
    if a.what == "env":
        r = bench.measure_env(a.scenario, a.batch, a.agents or 6, a.compile, device=a.device)
        out = {"rate": r["rate"], "step_ms": r["step_ms"]}
    elif a.what == "ratio":
        rows = env_ratio((a.agents or 48,), (a.compile,), blocks=a.blocks, B=a.batch, device=a.device,
                         layouts=(a.layout,))
        out = {"ratio": rows[0]["ratio"], "ms": rows[0]["ms"], "ms6": rows[0]["ms6"]}
    else:
        fps = bench.bench_train([a.algo], [a.agents or 6], a.rounds, (not a.eager_env,))
        out = {"fps": next(iter(fps.values()))}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
