"""``python -m smaddpg_trl.aggregate <multirun_dir> [metric=success] [out=<dir>]``

Turns a Hydra sweep into one table and one figure. Every job directory with a ``metrics.csv`` is a run; runs are
grouped by their overrides without ``seed`` (a configuration). Per configuration: the mean over seeds and its 95%
interval (Student's t; a rate's bounds clipped to [0, 1]) of each run's greedy evaluation (``eval.json``) when
every run has one, else of the mean of its last ``tail`` of ``metrics.csv`` rows (the table says which).
Writes ``aggregate.md`` (also printed), ``aggregate.csv`` and ``aggregate.png`` (success against episodes, the
seeds' range shaded, a scale schedule's switches marked) into ``out`` (default: ``multirun_dir``)."""

from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from .cli import parse_kv, require, run_cli
from .metrics import read_metrics
from .stats import bounds, mean_ci

HIDDEN = ("seed", "hydra.", "trainer.progress", "resume", "out_dir")  # overrides that do not make a configuration


def tabled() -> dict[str, str | None]:
    """The table's metrics and a rate's label: ``success``, every scenario's declared rates, ``reward`` (None)."""
    from .envs.scenarios import SCENARIOS

    rates = {k.name: k.label or k.name for sc in SCENARIOS.values() for k in sc.info_keys if k.rate}
    return {"success": "success", **rates, "reward": None}


@dataclass
class Run:
    overrides: list[str]  # those that define a configuration
    seed: int
    metrics: dict[str, list[float]]
    eval: dict | None
    phases: list | None = None  # (start, end, N) of each stretch of its scale schedule (`Schedule.switches`)

    def final(self, key: str, tail: float) -> float | None:
        """The run's number for ``key``: its evaluation if it has one, else its last ``tail`` of training rows."""
        if self.eval is not None:
            return self.eval.get(key)
        col = self.metrics.get(key)
        if not col:
            return None
        k = max(1, math.ceil(len(col) * tail))
        return sum(col[-k:]) / k


def find_runs(root: Path) -> tuple[list[Run], list[str]]:
    """Every job directory with a metrics.csv (``.submitit`` and nested ``.hydra`` folders skipped). A run's seed is
    its override's, else its config's, else 0; its scale schedule's stretches are read from its config."""
    from omegaconf import OmegaConf

    runs, skipped = [], []
    for job in sorted({p.parent for p in root.rglob("metrics.csv") if ".submitit" not in p.parts}):
        metrics = read_metrics(job / "metrics.csv")
        if not metrics.get("episode"):
            skipped.append(f"{job.relative_to(root)} (no rows yet)")
            continue
        hydra, ev, phases = job / ".hydra", job / "eval.json", None
        ov = [str(o) for o in OmegaConf.load(hydra / "overrides.yaml")] if (hydra / "overrides.yaml").exists() else []
        cfg = OmegaConf.load(hydra / "config.yaml") if (hydra / "config.yaml").exists() else None
        seed = int(cfg.get("seed", 0)) if cfg is not None else 0
        seed = next((int(o.split("=", 1)[1]) for o in ov if o.startswith("seed=")), seed)
        if cfg is not None and "schedule" in cfg:
            from .schedule import Schedule

            sched = Schedule(cfg.schedule.phases, cfg.schedule.cycle, default=cfg.scenario.n_agents)
            phases = sched.switches(0, int(metrics["episode"][-1]))
        keep = sorted(o for o in ov if not o.lstrip("+~").startswith(HIDDEN))
        runs.append(Run(keep, seed, metrics, json.loads(ev.read_text()) if ev.exists() else None, phases))
    return runs, skipped


def table(groups: dict[str, list[Run]], tail: float) -> tuple[list[str], list[dict]]:
    """Keys and rows of the table: a row per configuration (label -> its runs)."""
    rates = tabled()
    keys = [k for k in rates if any(r.final(k, tail) is not None for runs in groups.values() for r in runs)]
    rows = []
    for label, runs in groups.items():
        row = {"configuration": label, "seeds": " ".join(str(r.seed) for r in sorted(runs, key=lambda r: r.seed)),
               "n": len(runs), "source": "eval" if all(r.eval is not None for r in runs) else "train"}
        for k in keys:
            xs = [x for x in (r.final(k, tail) for r in runs) if x is not None]
            m, h = mean_ci(xs) if xs else (float("nan"), float("nan"))
            row[k], row[f"{k}_ci95"] = m, h
            row[f"{k}_lo"], row[f"{k}_hi"] = bounds(m, h, rate=rates[k] is not None)
        rows.append(row)
    return keys, rows


def markdown(keys: list[str], rows: list[dict], tail: float) -> str:
    rates = tabled()

    def cell(row, k):
        m, h = row[k], row[f"{k}_ci95"]
        if rates[k] is not None:
            bounds = f" [{100 * row[k + '_lo']:.1f}, {100 * row[k + '_hi']:.1f}]"
            return f"{100 * m:.1f}" + ("" if math.isnan(h) else bounds)
        return f"{m:.2f}" + ("" if math.isnan(h) else f" ± {h:.2f}")

    head = ["configuration", "seeds"] + [k if rates[k] is None else f"{rates[k]} %" for k in keys] + ["from"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 2 + "---:|" * len(keys) + "---|"]
    for r in rows:
        src = "eval.json" if r["source"] == "eval" else f"last {100 * tail:.0f}% of training"
        lines.append("| " + " | ".join([f"`{r['configuration']}`", r["seeds"]] + [cell(r, k) for k in keys] + [src])
                     + " |")
    return "\n".join(lines) + ("\n\nmean over seeds and the 95% confidence interval of the mean (Student's t, n−1 "
                                "d.o.f.): ± half-width, for rates [low, high] clipped to [0, 100] %\n")


def plot(groups: dict[str, list[Run]], metric: str, out: Path) -> Path | None:
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5))  # not pyplot's: nothing to close
    ax = fig.subplots()
    for i, (label, runs) in enumerate(groups.items()):
        curves = [(np.asarray(r.metrics["episode"]), np.asarray(r.metrics[metric])) for r in runs
                  if metric in r.metrics]
        if not curves:
            continue
        grid = min(curves, key=lambda c: c[0][-1])[0]  # the shortest run's episodes (jobs may still run)
        ys = np.stack([np.interp(grid, e, y) for e, y in curves])
        colour = f"C{i % 10}"
        ax.plot(grid, ys.mean(0), color=colour, lw=1.6, label=f"{label} ({len(curves)} seeds)")
        if len(curves) > 1:
            ax.fill_between(grid, ys.min(0), ys.max(0), color=colour, alpha=0.2, lw=0)
    if not ax.lines:
        return None
    phases = next(iter(groups.values()))[0].phases or []  # a scale schedule: the stretches at another N shaded
    for j, (a, b, n) in enumerate(phases):
        if n != phases[0][2]:
            ax.axvspan(a, b, color="0.85", lw=0, zorder=0, label=f"N = {n}" if j == 1 else None)
    ax.set(xlabel="episode", ylabel=metric + " (training, exploring)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("mean over seeds; coloured band: the seeds' range" + ("; grey: the scale schedule's other N"
                                                                         if len(phases) > 1 else ""))
    fig.tight_layout()
    path = out / "aggregate.png"
    fig.savefig(path, dpi=110)
    return path


def aggregate(root: Path, metric: str = "success", out: Path | None = None, tail: float = 0.1) -> dict:
    runs, skipped = find_runs(root)
    require(bool(runs), f"no runs under {str(root)!r} (no job directory with a metrics.csv that has rows)")
    common = set.intersection(*(set(r.overrides) for r in runs))  # shared by every job: shown once, below
    groups: dict[str, list[Run]] = {}
    for r in runs:
        groups.setdefault(" ".join(o for o in r.overrides if o not in common) or "(one configuration)", []).append(r)
    groups = dict(sorted(groups.items()))
    require(any(metric in r.metrics for r in runs),
            f"metric must be a metrics.csv column; {metric!r} is not one of {sorted(runs[0].metrics)}")
    keys, rows = table(groups, tail)
    out = out or root
    out.mkdir(parents=True, exist_ok=True)
    md = markdown(keys, rows, tail) + (f"common to every job: `{' '.join(sorted(common))}`\n" if common else "")
    (out / "aggregate.md").write_text(md)
    with open(out / "aggregate.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return {"markdown": md, "rows": rows, "skipped": skipped, "figure": plot(groups, metric, out), "out": out}


def main(argv: list[str]) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    require(bool(argv) and "=" not in argv[0],
            "usage: python -m smaddpg_trl.aggregate <multirun_dir> [metric=success] [out=<dir>] [tail=0.1]")
    root = Path(argv[0])
    a = parse_kv(argv[1:], {"metric": (str, "success"), "out": (str, ""), "tail": (float, 0.1)})
    require(root.is_dir(), f"multirun_dir {str(root)!r} is not a directory")
    require(0 < a["tail"] <= 1, f"tail must be in (0, 1], got {a['tail']}")
    res = aggregate(root, a["metric"], Path(a["out"]) if a["out"] else None, a["tail"])
    print(res["markdown"])
    for s in res["skipped"]:
        print(f"skipped: {s}", file=sys.stderr)
    print(f"wrote {res['out'] / 'aggregate.md'}, {res['out'] / 'aggregate.csv'}"
          + (f", {res['figure']}" if res["figure"] else ""))
    return 0


if __name__ == "__main__":
    run_cli(main)
