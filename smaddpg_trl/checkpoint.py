"""Checkpoint files that cannot run code when they are read.

A checkpoint holds only what ``torch.load(weights_only=True)`` reads: tensors, containers, strings and numbers; a
TensorDict is written as ``{"__tensordict__": {...}, "batch_size": [...]}`` and a NumPy array (its RNG state) as
``{"__ndarray__": tensor}`` (`to_plain` / `from_plain`). Older checkpoints pickled those objects: a safe load refuses
them and names the one-time conversion for trusted files, ``python -m smaddpg_trl.checkpoint migrate <run_dir or
file.pt> [...]`` (each original kept as ``<file>.unsafe-orig``). Any other object is refused without being executed.

``python -m smaddpg_trl.checkpoint export <run_dir> <dest_dir>`` writes what acting needs (`export_policy`): a
directory that `evaluate` and `render` read as a run, a few hundred KB instead of the training state's MB."""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
from enum import Enum
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase

from .cli import run_cli
from .config import ConfigError

TD, ND = "__tensordict__", "__ndarray__"
LEGACY = ("tensordict.", "numpy.")  # what older checkpoints pickled: tensordict and NumPy reconstructors
MIGRATE = "python -m smaddpg_trl.checkpoint migrate"


def to_plain(obj):
    """``obj`` with every TensorDict and NumPy array replaced by a tagged dict of tensors."""
    if isinstance(obj, TensorDictBase):
        return {TD: {k: to_plain(v) for k, v in obj.items()}, "batch_size": list(obj.batch_size)}
    if isinstance(obj, np.ndarray):
        return {ND: torch.from_numpy(obj.copy())}
    if isinstance(obj, dict):
        return type(obj)((k, to_plain(v)) for k, v in obj.items())
    if isinstance(obj, (list, tuple)):
        return type(obj)(to_plain(v) for v in obj)
    if isinstance(obj, Enum):  # a config `Choice` (a StrEnum): its plain string
        return obj.value
    return obj


def from_plain(obj):
    """The inverse of `to_plain` (a TensorDict is rebuilt on its tensors' device)."""
    if isinstance(obj, dict):
        if TD in obj:
            return TensorDict({k: from_plain(v) for k, v in obj[TD].items()}, batch_size=obj["batch_size"])
        if ND in obj:
            return obj[ND].numpy()
        return type(obj)((k, from_plain(v)) for k, v in obj.items())
    if isinstance(obj, (list, tuple)):
        return type(obj)(from_plain(v) for v in obj)
    return obj


def save_atomic(obj, path: Path) -> None:
    """`torch.save` (in the safe form) to a temp file, fsync, then rename: a crash leaves the old file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp, plain = path.with_name(path.name + f".tmp{os.getpid()}"), to_plain(obj)  # converted first: not a write error
    try:
        with open(tmp, "wb") as f:
            torch.save(plain, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except RuntimeError as e:  # torch's zip writer reports a full disk as a RuntimeError: say what it is, in one line
        raise OSError(f"could not write {path} ({e}); is the disk full? The earlier checkpoint is kept") from e
    finally:  # a failed write leaves no temp file behind (a kill -9 may)
        tmp.unlink(missing_ok=True)


def write_checkpoint(ckpt_dir: Path, name: str, state: dict, buffers: dict | None = None, episode: int = 0) -> Path:
    """Write ``ckpt_dir/name`` atomically; ``buffers`` (the replay buffers) go first to ``replay-<episode>.pt``,
    which the checkpoint names, and older buffer files go only after: a crash leaves a consistent ``last.pt``."""
    if buffers is not None:
        state = {**state, "replay": f"replay-{episode}.pt"}
        save_atomic(buffers, ckpt_dir / state["replay"])
    save_atomic(state, ckpt_dir / name)
    if name == "last.pt":  # buffer files last.pt does not name go, and so do a killed process's temp files
        stale = [old for old in ckpt_dir.glob("replay-*.pt") if old.name != state.get("replay")]
        for old in stale + list(ckpt_dir.glob("*.pt.tmp*")):
            old.unlink(missing_ok=True)
    return ckpt_dir / name


FLIGHT_KEYS = {"trainer": ("teacher", "teacher_label", "teacher_envs", "teacher_margin", "teacher_horizon",
                             "intervention_cost", "near_miss_priority"),
               "algo": ("teacher_weight", "teacher_interventions_only", "teacher_intervention_weight")}
"""Keys an older stored config holds outside ``flight``."""
RETIRED = {"set_attention": False, "global_loss": "mle", "teacher_interventions_only": False,
           "contact_features": False, "contact_horizon": None, "arrival_needs_margin": False}
"""Options an older stored config may hold that are gone, with the value that means off (None: any value)."""


def upgrade_config(stored: dict) -> dict:
    """A stored config on today's layout, in place: flight keys go to ``flight``; ``fused``/``compile``: ``backend``;
    `RETIRED` options go (one that was on: `ConfigError`, the run cannot be rebuilt)."""
    for k in FLIGHT_KEYS["trainer"]:
        if k in stored.get("trainer", {}):
            stored.setdefault("flight", {})[k] = stored["trainer"].pop(k)
    for side in ("algo", "adversary_algo"):
        a = stored.get(side) or {}
        for k in FLIGHT_KEYS["algo"]:
            if k in a:
                stored.setdefault("flight", {}).setdefault(side, {})[k] = a.pop(k)
        if "fused" in a or "compile" in a:
            fused, compiled = a.pop("fused", True), a.pop("compile", None)
            a.setdefault("backend", "torchrl" if not fused else {None: "auto", True: "compiled"}.get(compiled, "fused"))
    world, flight = (stored.get("scenario") or {}).get("world"), stored.get("flight") or {}
    for where, d in (("algo", stored.get("algo")), ("adversary_algo", stored.get("adversary_algo")),
                     ("scenario.world", world), ("flight.algo", flight.get("algo")),
                     ("flight.adversary_algo", flight.get("adversary_algo"))):
        for k, off in RETIRED.items():
            if isinstance(d, dict) and k in d and (v := d.pop(k)) != off and off is not None:
                raise ConfigError(f"the run was trained with {where}.{k}={v!r}, an option this version does not have")
    return stored


def load_checkpoint(path: Path, device) -> dict:
    """Read with ``weights_only=True``, its config upgraded; an unreadable, old-format or unsafe file: `ConfigError`."""
    try:
        state = from_plain(torch.load(path, map_location=device, weights_only=True))
    except Exception as e:
        names = []
        with contextlib.suppress(Exception):
            if isinstance(e, pickle.UnpicklingError):  # the globals its pickle names, read without unpickling them
                names = torch.serialization.get_unsafe_globals_in_checkpoint(path)
        if not names:  # truncated, corrupt, not a torch file
            raise ConfigError(f"checkpoint {path} cannot be read ({type(e).__name__}); it was left untouched") from None
        if all(n.startswith(LEGACY) for n in names):
            raise ConfigError(f"checkpoint {path} was written before 2026-12-15 (pickled TensorDict/NumPy objects, "
                              f"which a safe load refuses); if you trust the file, convert it once with: "
                              f"{MIGRATE} {path}") from None
        shown = ", ".join(n for n in names if not n.startswith(LEGACY)) or "unknown objects"
        raise ConfigError(f"checkpoint {path} holds objects a safe load refuses ({shown}): it was not loaded "
                          "and was left untouched") from None
    if isinstance(state, dict) and isinstance(state.get("config"), dict):
        upgrade_config(state["config"])
    return state


def migrate(path: Path) -> str:
    """Convert one trusted old-format file in place (the original kept as ``<file>.unsafe-orig``)."""
    with contextlib.suppress(pickle.UnpicklingError):
        torch.load(path, map_location="cpu", weights_only=True)
        return f"{path}: already in the safe format, unchanged"
    orig = path.with_name(path.name + ".unsafe-orig")
    if orig.exists():
        raise ConfigError(f"{orig} exists already: move it away first (nothing was changed)")
    state = torch.load(path, map_location="cpu", weights_only=False)  # the user vouched for this file
    try:  # the original stays, under its new name, before the converted file replaces it
        os.link(path, orig)
    except OSError:  # no hard links on this file system
        shutil.copy2(path, orig)
    save_atomic(state, path)
    return f"{path}: converted (original kept as {orig.name})"


def export_policy(run_dir: Path, dest: Path, checkpoint: str = "last") -> Path:
    """``dest/checkpoints/<checkpoint>.pt``: the run's config and each side's acting state (actors, policy averages;
    SMADDPG's central parameters and global network), without critics, optimisers, memories or the replay."""
    from .algos.base import actor_entries

    state = load_checkpoint(Path(run_dir) / "checkpoints" / f"{checkpoint}.pt", "cpu")
    sides = {}
    for k, side in state["sides"].items():
        learners = {g: {"loss": actor_entries(lr["loss"]), **{n: lr[n] for n in ("policy_ema",) if n in lr}}
                    for g, lr in side["learners"].items()}
        sides[k] = {n: side[n] for n in ("name", "central", "global_net", "seen") if n in side} | {"learners": learners}
    out = Path(dest) / "checkpoints" / f"{checkpoint}.pt"
    if out.exists():
        raise ConfigError(f"{out} exists already: choose another destination (nothing is overwritten)")
    keep = ("config", "episode", "frames", "obs_dims", "max_agents")
    save_atomic({**{n: state[n] for n in keep}, "policy_only": True, "sides": sides}, out)
    return out


def main(argv: list[str]) -> int:
    if len(argv) == 3 and argv[0] == "export":
        print(export_policy(Path(argv[1]), Path(argv[2])))
        return 0
    if len(argv) < 2 or argv[0] != "migrate":
        raise ConfigError(f"usage: {MIGRATE} <run_dir or file.pt> [...]  (once, on checkpoints you trust: it reads "
                          "them the unsafe way), or: python -m smaddpg_trl.checkpoint export <run_dir> <dest_dir>")
    files: list[Path] = []
    for a in map(Path, argv[1:]):
        if a.is_dir():
            if not (found := sorted((a / "checkpoints").glob("*.pt")) or sorted(a.glob("*.pt"))):
                raise ConfigError(f"{a} holds no checkpoints (*.pt in it or in its checkpoints/)")
            files += found
        elif a.is_file():
            files.append(a)
        else:
            raise ConfigError(f"{a}: no such file or directory")
    for f in files:
        print(migrate(f))
    return 0


if __name__ == "__main__":
    run_cli(main)
