"""The run log: a `metrics.csv` row per round (and to W&B), the progress bar and the curves figure; the scenario's
`InfoKey` declaration says which diagnostics it logs."""

import sys
import time
from pathlib import Path

from tqdm import tqdm

from .metrics import MetricsWriter, csv_columns, plot_curves


class RunLog:
    def __init__(self, run_dir: Path, columns: list[str], episodes: int, done: int, logger=None,
                 info_keys: tuple = (), desc: str = "", progress: bool = True):
        self.run_dir, self.logger, self.episodes = Path(run_dir), logger, episodes
        self.episode_keys = csv_columns(info_keys)[2:]  # after episode, frames
        self.rates = tuple(k for k in info_keys if k.rate and k.log)
        self.writer = MetricsWriter(self.run_dir / "metrics.csv", columns)
        self.writer.truncate_after(done)  # a resumed run drops the rows past its checkpoint
        self.start, self.desc, self.t0 = min(done, episodes), desc, time.monotonic()
        self.bar = tqdm(total=episodes, initial=self.start, unit="ep", dynamic_ncols=True, desc=desc,
                        disable=None if progress else True)  # None: no bar when stderr is not a terminal (logs)
        self.lines = progress and self.bar.disable  # a log file instead gets a plain line every tenth of the run

    def record(self, r: dict, **counters) -> dict:
        """A round's result (`loop.run_round`) as a metrics.csv row, written (and sent to W&B)."""
        row = {"episode": counters.pop("episode"), "frames": counters.pop("frames"),
               **{k: r[k].mean().item() for k in self.episode_keys if k in r},
               **{k: v.item() for k, v in r["losses"].items()}, **counters,  # counters: updates, fps, wall_s
               **{f"time_{k}": v for k, v in r["time"].items()}}  # the round's named timing sections (s)
        self.writer.write(row)
        if self.logger is not None:
            self.logger.log(row, step=row["episode"])
        return row

    def progress(self, episodes: int, row: dict) -> None:
        self.bar.update(min(episodes, self.episodes - self.bar.n))
        self.bar.set_postfix({"N": f"{row['n_agents']:.0f}", "succ": f"{row['success']:.2f}",
                              **{k.name: f"{row[k.name]:.2f}" for k in self.rates}}, refresh=False)
        e = min(row["episode"], self.episodes)
        if self.lines and (e - episodes) * 10 // self.episodes < e * 10 // self.episodes:
            print(tqdm.format_meter(e, self.episodes, time.monotonic() - self.t0, prefix=self.desc, unit="ep",
                                    initial=self.start, postfix=self.bar.postfix), file=sys.stderr, flush=True)

    def curves(self, title: str, phases, step: int) -> Path | None:
        """``curves.png`` from metrics.csv (also to W&B)."""
        path = plot_curves(self.run_dir / "metrics.csv", self.run_dir / "curves.png", title=title, phases=phases,
                           rates=self.rates)
        if self.logger is not None and path is not None:
            self.logger.log_figure(path, step=step)
        return path
