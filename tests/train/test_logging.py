"""W&B never blocks (offline without a key), the CSV is always written, the curves figure is drawn."""

from __future__ import annotations

import os

import pytest
import torch

from smaddpg_trl.metrics import MetricsWriter, plot_curves, read_metrics
from smaddpg_trl.trainer import Trainer

from .helpers import cfg


def test_wandb_without_a_key_runs_offline_and_csv_is_still_written(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("WANDB")}
    home = tmp_path / "home"
    home.mkdir()
    run = tmp_path / "run"
    import subprocess
    import sys

    from .helpers import TINY

    p = subprocess.run([sys.executable, "-m", "smaddpg_trl.train", "logger=wandb", "scenario=planning",
                        "scenario.n_agents=2", f"hydra.run.dir={run}", *TINY], capture_output=True, text=True,
                       cwd=tmp_path, env={**env, "HOME": str(home), "MPLBACKEND": "Agg"}, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert (run / "metrics.csv").exists()
    offline = list((run / "wandb").glob("offline-run-*"))
    assert offline, f"no offline W&B run in {list((run / 'wandb').iterdir()) if (run / 'wandb').exists() else []}"
    # a resume continues the same W&B run (its id is in the checkpoint)
    from smaddpg_trl.checkpoint import load_checkpoint

    run_id = load_checkpoint(run / "checkpoints" / "last.pt", "cpu")["logger_id"]
    assert run_id and offline[0].name.endswith(run_id)
    p = subprocess.run([sys.executable, "-m", "smaddpg_trl.train", "logger=wandb", "scenario=planning",
                        "scenario.n_agents=2", f"hydra.run.dir={run}", *TINY, "trainer.episodes=24", "resume=true"],
                       capture_output=True, text=True, cwd=tmp_path, env={**env, "HOME": str(home),
                                                                           "MPLBACKEND": "Agg"}, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    runs = sorted((run / "wandb").glob("offline-run-*"))
    assert len(runs) == 2 and all(r.name.endswith(run_id) for r in runs)


def test_metrics_writer_keeps_columns_and_truncates_after_an_episode(tmp_path):
    w = MetricsWriter(tmp_path / "m.csv", ["episode", "reward", "success", "loss"])
    for e in (8, 16, 24):
        w.write({"episode": e, "reward": -e / 10, "success": 0.5})  # no loss yet: empty cell
    w2 = MetricsWriter(tmp_path / "m.csv")  # a resumed run reads the header back
    assert w2.columns == ["episode", "reward", "success", "loss"]
    w2.truncate_after(16)
    m = read_metrics(tmp_path / "m.csv")
    assert m["episode"] == [8.0, 16.0] and m["reward"] == [-0.8, -1.6]
    assert all(x != x for x in m["loss"])  # NaN where nothing was logged
    assert plot_curves(tmp_path / "m.csv", tmp_path / "c.png", phases=[(0, 8, 6), (8, 16, 12)]).stat().st_size > 0


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_trains_on_cuda(tmp_path):
    tr = Trainer(cfg("device=cuda", "scenario=deception", "scenario.n_agents=3"), tmp_path)
    row = tr.train()
    assert row["episode"] == 16
    assert next(iter(tr.main.learners["agents"].actor_params)).device.type == "cuda"


SAFETY = ["collision_free", "collision_free_agents", "collisions_uav", "collisions_obstacle", "pseudo_collisions",
          "collisions_agents", "min_separation"]


def test_the_scenarios_declarations_give_todays_metrics_csv_and_eval_json_columns():
    """The contract: metrics.csv's per-episode columns and eval.json's metrics, in their order, per scenario."""
    from smaddpg_trl.envs.scenarios import SCENARIOS
    from smaddpg_trl.metrics import csv_columns, eval_columns

    head = ["episode", "frames", "n_agents", "reward", "success"]
    assert csv_columns(SCENARIOS["deception"].info_keys) == [*head, "adv_success", "arrived", "goal_dist",
                                                             "adv_goal_dist", "collisions", *SAFETY]
    for name in ("planning", "communication"):  # communication's goal_nearest is eval.json's only
        assert csv_columns(SCENARIOS[name].info_keys) == [*head, "arrived", "goal_dist", "collisions", *SAFETY]
    tail = ["reward", "arrived", "collisions", *SAFETY]
    assert eval_columns(SCENARIOS["deception"].info_keys) == ["success", "adv_success", *tail, "goal_dist",
                                                              "adv_goal_dist", "path_length"]
    assert eval_columns(SCENARIOS["communication"].info_keys) == ["success", *tail, "goal_dist", "goal_nearest",
                                                                  "path_length"]
    assert eval_columns(SCENARIOS["planning"].info_keys) == ["success", *tail, "goal_dist", "path_length"]


def test_one_contact_step_makes_an_episode_not_collision_free():
    """The safety record on hand-made episodes: collision_free = success and no real contact at any step; the
    contacts split by kind, pseudo-collisions summed, min_separation the episode's closest gap."""
    import torch
    from tensordict import TensorDict

    from smaddpg_trl.loop import RoundStats

    B, n = 3, 2
    mask = torch.ones(B, n, dtype=torch.bool)
    still = torch.zeros(B, n, dtype=torch.bool)
    td = TensorDict({"agents": {"mask": mask, "position": torch.zeros(B, n, 3), "arrived": still}}, batch_size=[B])
    stats = RoundStats(td, set(), "agents")
    zero = torch.zeros(B, 1)
    for t in range(4):
        hit = torch.zeros(B, 1)
        if t == 2:
            hit[1] = 2.0  # env 1: two UAVs touch at one step of four
        # every UAV flies 3 m a step along x; UAV 1 of env 0 arrives after step 1 (then hovers, 3 m more)
        arrived = still.clone()
        arrived[0, 1] = t >= 1
        pos = torch.zeros(B, n, 3)
        pos[..., 0] = 3.0 * (t + 1)
        nxt = TensorDict({"agents": {"reward": torch.zeros(B, n, 1), "position": pos, "arrived": arrived},
                          "collisions": hit, "collisions_uav": hit,
                          "collisions_obstacle": zero, "pseudo_collisions": torch.full((B, 1), 1.0),
                          "collisions_agents": hit,
                          "min_separation": torch.tensor([[5.0 + t], [-0.5 if t == 2 else 3.0], [7.0]])},
                         batch_size=[B])
        stats.step(nxt)
    end = TensorDict({"success": torch.tensor([[1.0], [1.0], [0.0]]),
                      "agents": {"arrived": mask.clone()}}, batch_size=[B])
    out = stats.result(end, torch.full((B,), n), None, {})
    assert out["collision_free"].tolist() == [1.0, 0.0, 0.0]  # env 2 is contact-free but did not succeed
    assert out["collision_free_agents"].tolist() == [1.0, 0.0, 0.0] and out["collisions_agents"].tolist() == [0, 2, 0]
    assert out["collisions"].tolist() == [0.0, 2.0, 0.0] and out["collisions_uav"].tolist() == [0.0, 2.0, 0.0]
    assert out["pseudo_collisions"].tolist() == [4.0, 4.0, 4.0]
    assert out["min_separation"].tolist() == [5.0, -0.5, 7.0]
    # the path flown until arrival, mean over the UAVs: env 0 (12 + 6) / 2 m, the others 12 m
    assert out["path_length"].tolist() == [9.0, 12.0, 12.0]


@pytest.mark.parametrize("done, lines", [(0, 10), (64, 5)])
def test_progress_into_a_log_file_is_a_plain_line_every_tenth_of_the_run(tmp_path, capsys, done, lines):
    from smaddpg_trl.runlog import RunLog

    log = RunLog(tmp_path, ["episode", "success"], episodes=128, done=done, desc="planning/smaddpg")
    for e in range(done + 8, 129, 8):  # rounds of 8 episodes; stderr is captured here, not a terminal
        log.progress(8, {"episode": e, "n_agents": 6.0, "success": e / 128})
    out = capsys.readouterr().err.splitlines()
    assert len(out) == lines and "\r" not in "".join(out)
    assert out[-1].startswith("planning/smaddpg: 100%") and "128/128" in out[-1] and "N=6, succ=1.00" in out[-1]
    assert f"{done + 16}/128" in out[0]  # the first tenth crossed: 16 from the start, 80 from a resume at 64
    RunLog(tmp_path, ["episode", "success"], episodes=128, done=0, progress=False).progress(
        8, {"episode": 128, "n_agents": 6.0, "success": 1.0})
    assert capsys.readouterr().err == ""
