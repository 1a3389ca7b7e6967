"""``python -m smaddpg_trl.train scenario=deception algo=smaddpg [key=value ...]`` (Hydra).

Writes into the Hydra run directory: ``metrics.csv``, ``curves.png``, ``checkpoints/{last,best}.pt``
and Hydra's ``.hydra/config.yaml``. ``resume=true`` continues the run in ``hydra.run.dir`` from its
last checkpoint; ``resume=<run_dir>`` continues that run (in that directory).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from .config import ConfigError, register_configs, validate

register_configs()


def run(cfg: DictConfig, run_dir: Path) -> dict:
    from .trainer import Trainer, load_checkpoint, make_logger

    validate(cfg)
    resume = cfg.resume
    if resume not in (False, None, "false", "False"):
        if resume not in (True, "true", "True"):
            run_dir = Path(str(resume))
            if not run_dir.is_dir():
                raise ConfigError(f"resume must be true, false or an existing run directory, got {str(resume)!r}")
        ckpt = run_dir / "checkpoints" / "last.pt"
        if not ckpt.exists():  # checked before a Trainer is built
            raise ConfigError(f"resume: no checkpoint at {ckpt}")
    else:
        ckpt = None
        if (run_dir / "metrics.csv").exists():
            raise ConfigError(f"{run_dir} already holds a run (metrics.csv); pass resume=true to continue it "
                              "or choose another hydra.run.dir")
    run_dir.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, run_dir)
    if ckpt is not None:
        trainer.load_state_dict(load_checkpoint(ckpt, trainer.device))
    logger = make_logger(cfg, run_dir)
    try:
        row = trainer.train(logger)
    finally:
        if logger is not None:
            logger.close()
    print(f"run directory: {run_dir}\n  curves: {run_dir / 'curves.png'}\n  checkpoint: "
          f"{run_dir / 'checkpoints' / 'last.pt'}\n  last row: " +
          ", ".join(f"{k}={row[k]:.3g}" for k in ("episode", "n_agents", "reward", "success", "adv_success")
                    if k in row))
    return row


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    run_dir = Path(cfg.out_dir) if cfg.out_dir else Path(HydraConfig.get().runtime.output_dir)
    try:
        run(cfg, run_dir)
    except (ConfigError, ValueError) as e:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
