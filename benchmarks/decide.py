"""Cost per decision (one env step of actions for the whole batch) of the classical baseline and of a trained policy.

    python benchmarks/decide.py [--scenario planning] [--agents 6] [--repeats 20]

The scripted baseline (`ScriptedPolicy`: Hungarian assignment, then RVO or repulsion; the assignment at step 0
excluded) against SMADDPG's trained-policy shape (its local actors; the global network's assignment excluded), at
B = 1 and 1024; medians of ``--repeats`` steps, ms per env step.
"""

from __future__ import annotations

import argparse
import statistics
import time

from common import threads, train_config


def median_ms(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return 1000 * statistics.median(ts)


def main(argv: list[str] | None = None) -> None:
    import torch

    from smaddpg_trl.envs import make_env
    from smaddpg_trl.policy import Policy, build_sides
    from smaddpg_trl.scripted import ScriptedPolicy

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="planning")
    p.add_argument("--agents", type=int, default=6)
    p.add_argument("--repeats", type=int, default=20)
    a = p.parse_args(argv)
    torch.set_num_threads(threads())
    print(f"# cost per decision — {a.scenario}, N = {a.agents}, {threads()} threads, torch {torch.__version__}; "
          f"median of {a.repeats} steps, ms per env step for the whole batch")
    print("\n| policy | B = 1 | B = 1024 |\n|---|---:|---:|")
    rows: dict = {}
    for B in (1, 1024):
        env = make_env(a.scenario, num_envs=B, n_agents=a.agents, max_agents=a.agents, seed=0)
        td = env.reset()
        for avoid in ScriptedPolicy.AVOID:
            pol = ScriptedPolicy(env, avoid=avoid)
            pol(td)  # the assignment, once
            step = td.clone()
            step["step_count"] = torch.ones_like(step["step_count"])
            ms = median_ms(lambda pol=pol, step=step: pol(step), a.repeats)
            rows.setdefault(f"scripted, Hungarian + {avoid}", []).append(ms)
        cfg = train_config([f"scenario={a.scenario}", "algo=smaddpg", f"scenario.n_agents={a.agents}",
                            f"scenario.max_agents={a.agents}", "trainer.progress=false"])
        algos, _, assign = build_sides(cfg, env, total_steps=1)
        policy = Policy(env, algos, assign, cfg)
        with torch.no_grad():
            _, targets, _ = policy.act(td.clone(), min(assign.values()), None, False)
            act = lambda policy=policy, td=td, targets=targets: policy.act(td.clone(), -1, targets, False)  # noqa: E731
            rows.setdefault("SMADDPG local actors", []).append(median_ms(act, a.repeats))
    for k, (b1, b1024) in rows.items():
        print(f"| {k} | {b1:.2f} | {b1024:.1f} |")


if __name__ == "__main__":
    main()
