"""What a run leaves behind: ``metrics.csv`` (always), W&B scalars (``logger=wandb``), ``curves.png``.

The CSV is one table with a row per round, written by hand: TorchRL's `CSVLogger` writes one file per scalar."""

from __future__ import annotations

import csv
import os
import warnings
from pathlib import Path

SECTIONS = ("act", "env", "store", "update", "global")
"""Timing sections of a round (metrics.csv ``time_<section>``, s): host wall-clock, no device sync."""
SAFETY_SUMS = ("collisions_uav", "collisions_obstacle", "pseudo_collisions", "collisions_agents")
"""Per-step counts an episode sums."""
SAFETY_COLUMNS = ("collision_free", "collision_free_agents", *SAFETY_SUMS, "min_separation")
"""The per-episode safety record beside ``collisions``: ``collision_free`` = success and no real contact of any UAV;
``collision_free_agents`` = success and no real contact of a cooperator; ``min_separation`` = closest surface gap, m."""


def csv_columns(info_keys) -> list[str]:
    """metrics.csv's per-episode columns for a scenario's declared `InfoKey`s (losses and timings follow)."""
    logged = [k for k in info_keys if k.log]
    return (["episode", "frames", "n_agents", "reward", "success", *(k.name for k in logged if k.rate), "arrived",
             *(k.name for k in logged if not k.rate), "collisions", *SAFETY_COLUMNS])


def eval_columns(info_keys) -> list[str]:
    """eval.json's per-episode metrics for a scenario's declared `InfoKey`s, in their order."""
    return ["success", *(k.name for k in info_keys if k.rate), "reward", "arrived", "collisions", *SAFETY_COLUMNS,
            *(k.name for k in info_keys if not k.rate), "path_length"]


class MetricsWriter:
    """Appends rows to ``metrics.csv``; the columns are fixed by the first row (missing values stay empty)."""

    def __init__(self, path: Path, columns: list[str] | None = None):
        self.path, self.columns = Path(path), columns
        if self.path.exists() and self.path.stat().st_size > 0:
            with open(self.path, newline="") as f:
                self.columns = next(csv.reader(f))

    def write(self, row: dict) -> None:
        if self.columns is None:
            self.columns = list(row)
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            if f.tell() == 0:  # a new or empty file
                w.writeheader()
            w.writerow({k: "" if row.get(k) is None else f"{row[k]:.6g}" if isinstance(row[k], float) else row[k]
                        for k in self.columns})
            f.flush()
            os.fsync(f.fileno())

    def truncate_after(self, episode: int) -> None:
        """Drop rows past ``episode`` (a resumed run rewrites what the crashed one logged after its checkpoint)."""
        if not self.path.exists():
            return
        with open(self.path, newline="") as f:
            keep = [r for r in csv.DictReader(f) if int(float(r["episode"])) <= episode]
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.columns)
            w.writeheader()
            w.writerows(keep)
        os.replace(tmp, self.path)


def read_metrics(path: Path) -> dict[str, list[float]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols = rows[0].keys() if rows else []
    return {c: [float(r[c]) if r[c] not in ("", None) else float("nan") for r in rows] for c in cols}


class WandbSink:
    """W&B scalars and the curves figure. ``mode=auto``: online only with an API key configured (a failing start
    falls back to offline). ``run_id``: a resumed run continues its W&B run (which drops the replayed, equal rows)."""

    def __init__(self, cfg_logger, run_dir: Path, run_name: str, config: dict, run_id: str | None = None):
        import wandb

        mode = cfg_logger.mode
        if mode == "auto":
            has_key = bool(os.environ.get("WANDB_API_KEY")) or Path("~/.netrc").expanduser().exists()
            mode = os.environ.get("WANDB_MODE") or ("online" if has_key else "offline")
        self.wandb = wandb
        kw = dict(project=cfg_logger.project, name=run_name, dir=str(run_dir), config=config, reinit=True, id=run_id,
                  resume="allow" if run_id else None, settings=wandb.Settings(init_timeout=30, silent=True))
        try:
            self.run = wandb.init(entity=cfg_logger.entity, mode=mode, **kw)
        except Exception as e:  # network, auth: keep training, log offline
            warnings.warn(f"wandb could not start in mode {mode!r} ({e}); logging offline instead", stacklevel=2)
            self.run = wandb.init(mode="offline", **kw)
        self.id = getattr(self.run, "id", None)

    def log(self, row: dict, step: int) -> None:
        self.run.log({k: v for k, v in row.items() if isinstance(v, (int, float))}, step=step)

    def log_figure(self, path: Path, step: int) -> None:
        if path.exists():
            self.run.log({"curves": self.wandb.Image(str(path))}, step=step)

    def close(self) -> None:
        self.run.finish()


def plot_curves(metrics_path: Path, out: Path, title: str = "", phases: list | None = None,
                rates: tuple = ()) -> Path | None:
    """Reward, success and the scenario's declared rates against episodes; scale phases shaded."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    m = read_metrics(metrics_path)
    ep = m.get("episode")
    if not ep:
        return None
    fig = Figure(figsize=(11, 3.8))  # not pyplot's: the trainer's process keeps its backend, nothing to close
    ax_r, ax_s = fig.subplots(1, 2)
    ax_r.plot(ep, m["reward"], lw=1.2)
    ax_r.set_ylabel("episode reward (per agent)")
    shown = [("success", "success", "-"), *((k.name, k.label or k.name, "-") for k in rates),
             ("collision_free", "collision-free success", "--")]  # the last: success with no real contact
    for col, label, ls in shown:
        if col in m:
            ax_s.plot(ep, m[col], lw=1.2, ls=ls, label=label)
    ax_s.set(ylim=(-0.02, 1.02), ylabel="success at episode end")
    scales = sorted({s for _, _, s in phases or []})
    colours = dict(zip(scales, ["#dbe9f6", "#fbe3d6", "#e2f0d9", "#eee1f3"]))
    for ax in (ax_r, ax_s):
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
        if len(scales) > 1:  # shade the scale phases of the schedule
            for a, b, s in phases:
                ax.axvspan(a, b, color=colours.get(s, "#eeeeee"), lw=0, zorder=0)
    if len(scales) > 1:
        ax_r.legend(handles=[Patch(color=colours[s], label=f"N = {s}") for s in scales], loc="lower right", fontsize=8)
    ax_s.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out
