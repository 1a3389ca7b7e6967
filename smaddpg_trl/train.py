"""``python -m smaddpg_trl.train scenario=deception algo=smaddpg [key=value ...]`` (Hydra).

Writes into the Hydra run directory: ``metrics.csv``, ``curves.png``, ``eval.json``, ``checkpoints/{last,best}.pt``
(+ the replay buffers ``replay-<episode>.pt``) and ``.hydra/`` (a later invocation's under ``.hydra/<date_time>/``).
``resume=true`` continues the run in ``hydra.run.dir`` from its last checkpoint, ``resume=<run_dir>`` that run.
Exit codes: 0 done, 2 a user error (one line naming the parameter), 3 training diverged (NaN/Inf)."""

from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path
from typing import get_type_hints

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from .algos import ALGOS
from .checkpoint import FLIGHT_KEYS, load_checkpoint
from .cli import Choice, fail
from .config import CONF, SCHEMAS, ConfigError, TrainerConfig, adapt_defaults, register_configs, validate
from .flight import FlightConfig


def hydra_subdir(output_dir: str) -> str:
    """``hydra.output_subdir``: ``.hydra``, or ``.hydra/<date_time>`` when the run has one (never overwritten)."""
    first = Path(output_dir) / ".hydra"
    if not (first / "config.yaml").exists():
        return ".hydra"
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S")
    sub, i = stamp, 1
    while (first / sub).exists():
        sub, i = f"{stamp}_{i}", i + 1
    return f".hydra/{sub}"


def job_dirname(override_dirname: str) -> str:
    """``hydra.sweep.subdir``: the job's overrides (``algo=ddpg,seed=1``), hashed under the 255-byte name limit."""
    name = override_dirname or "defaults"
    if len(name.encode()) <= 200:
        return name
    return name.encode()[:180].decode(errors="ignore") + "~" + hashlib.sha1(name.encode()).hexdigest()[:10]


register_configs()
OmegaConf.register_new_resolver("smaddpg_trl_subdir", hydra_subdir, replace=True)
OmegaConf.register_new_resolver("smaddpg_trl_jobdir", job_dirname, replace=True)


def config_changes(old: dict, new: dict, prefix: str = "") -> list[str]:
    """``key: old -> new`` for every leaf that differs (``resume`` and ``trainer.progress`` aside)."""
    out = []
    for k in sorted(set(old) | set(new)):
        key, a, b = f"{prefix}{k}", old.get(k), new.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            out += config_changes(a, b, key + ".")
        elif a != b and key not in ("resume", "trainer.progress"):
            out.append(f"{key}: {a!r} -> {b!r}")
    return out


def run(cfg: DictConfig, run_dir: Path) -> dict:
    from .evaluate import evaluate, save
    from .metrics import WandbSink
    from .trainer import Trainer

    validate(cfg)
    resume = str(cfg.resume).lower()
    if resume not in ("false", "none", "true", "auto"):
        run_dir = Path(str(cfg.resume))
        if not run_dir.is_dir():
            raise ConfigError(f"resume must be true, false, auto or an existing run directory, got {str(cfg.resume)!r}")
    ckpt = run_dir / "checkpoints" / "last.pt"
    if resume in ("false", "none"):
        ckpt = None
        if (run_dir / "metrics.csv").exists():
            raise ConfigError(f"{run_dir} already holds a run (metrics.csv); pass resume=true to continue it "
                              "or choose another hydra.run.dir")
    elif not ckpt.exists():  # checked before a Trainer is built; auto: start (rows without a checkpoint are redone)
        if resume != "auto":
            raise ConfigError(f"resume: no checkpoint at {ckpt}")
        ckpt = None
    run_dir.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(cfg, run_dir)
    if ckpt is not None:
        state = load_checkpoint(ckpt, trainer.device)
        trainer.load_state_dict(state)
        if changed := config_changes(state["config"], OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)):
            print("resume: this run's config differs from the checkpoint's: " + ", ".join(changed), file=sys.stderr)
        if not trainer.load_replay(ckpt, state):
            print(f"resume: {ckpt} names no replay-buffer file (trainer.checkpoint_buffer=false when it was "
                  "written, or the file was removed): the buffers start empty and re-warm", file=sys.stderr)
    logger = None
    if cfg.logger.name == "wandb":  # run_id: the W&B run a resumed run logs on to
        logger = WandbSink(cfg.logger, run_dir, f"{cfg.scenario.name}-{cfg.algo.name}-s{cfg.seed}",
                           OmegaConf.to_container(cfg, resolve=True, enum_to_str=True), run_id=trainer.logger_id)
        trainer.logger_id = logger.id
    try:
        row = trainer.train(logger)
    finally:
        if logger is not None:
            logger.close()
    rates = [k.name for k in trainer.env.scenario.info_keys if k.rate]  # the scenario's declared rates
    print(f"run directory: {run_dir}\n  curves: {run_dir / 'curves.png'}\n  checkpoint: "
          f"{run_dir / 'checkpoints' / 'last.pt'}\n  last row: " +
          ", ".join(f"{k}={row[k]:.3g}" for k in ("episode", "n_agents", "reward", "success", *rates) if k in row))
    if cfg.trainer.eval_episodes:
        ev = evaluate(run_dir, cfg.trainer.eval_episodes, device=cfg.device)
        save(ev, run_dir / "eval.json")
        print(f"  evaluation ({ev['episodes']} greedy episodes, N={ev['n_agents']}): " +
              ", ".join(f"{k}={ev[k]:.3g} [{ev[k + '_ci95'][0]:.3g}, {ev[k + '_ci95'][1]:.3g}]"
                        for k in ("success", *rates) if k in ev) + f" -> {run_dir / 'eval.json'}")
    return row


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    run_dir = Path(cfg.out_dir) if cfg.out_dir else Path(hc.runtime.output_dir)
    from .trainer import TrainingDiverged

    try:
        for note in adapt_defaults(cfg, {o.lstrip("+~").split("=", 1)[0] for o in hc.overrides.task}):  # user keys
            print(f"note: {note}", file=sys.stderr)
        run(cfg, run_dir)
    except (ValueError, TrainingDiverged, OSError) as e:  # ConfigError is a ValueError; OSError: a file not written
        fail(e, 2 if isinstance(e, ValueError) else 3)


GROUPS = ("scenario", "algo", "adversary_algo", "schedule", "logger", "flight")
SIDES = ("algo", "adversary_algo")
RENAMED = {**{f"{side}.{k}": f"{side}.backend" for side in SIDES for k in ("fused", "compile")},
           **{f"trainer.{k}": f"flight.{k}" for k in FLIGHT_KEYS["trainer"]},
           **{f"{side}.{k}": f"flight.{side}.{k}" for side in SIDES for k in FLIGHT_KEYS["algo"]}}
"""Keys of earlier releases and where they live now (a stored checkpoint's config is upgraded on load)."""


def check_choices(argv: list[str]) -> None:
    """``algo=nope`` or ``algo.rank=nope``: one line naming the choices (Hydra's refusal lists ``base_*`` schemas)."""
    parts = [a.lstrip("+").partition("=") for a in argv]
    plain = [(k, v) for k, sep, v in parts
             if sep and v.replace("_", "").replace("-", "").replace(",", "").isalnum()]  # else Hydra decides
    picked = {k: v for k, v in plain if k in GROUPS}
    for key, _, _ in parts:
        if key in RENAMED:
            raise ConfigError(f"{key} is now {RENAMED[key]}" + (" (auto, fused, compiled or torchrl)"
                                                              if key.endswith(("fused", "compile")) else ""))
    for key, value in plain:
        if key in GROUPS:
            allowed = sorted(p.stem for p in (CONF / ("algo" if key == "adversary_algo" else key)).glob("*.yaml"))
        else:
            allowed = list(choice_field(key, picked) or ())
        for v in value.split(",") if allowed else ():  # a multirun sweep lists several
            if v not in allowed:
                raise ConfigError(f"{key} must be one of {', '.join(allowed)}; got {v!r}")


def choice_field(key: str, picked: dict[str, str]):
    """The `Choice` type of schema field ``key`` (``algo.rank``: the command line's algorithm, else conf's), or None."""
    group, _, name = key.partition(".")
    schema = {**SCHEMAS, "trainer": TrainerConfig, "flight": FlightConfig}.get(group)
    if group in SIDES:
        listed = OmegaConf.to_container(OmegaConf.load(CONF / "config.yaml").defaults)
        default = next((d[group] for d in listed if isinstance(d, dict) and group in d), None)
        algo = ALGOS.get(picked.get(group, default))
        schema = algo.config_class if algo is not None else None
    t = get_type_hints(schema).get(name) if schema is not None else None
    return t if isinstance(t, type) and issubclass(t, Choice) else None


def cli() -> None:
    try:
        check_choices(sys.argv[1:])
    except ConfigError as e:
        fail(e)
    main()


if __name__ == "__main__":
    cli()
