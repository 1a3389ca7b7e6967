"""Small helpers for command lines: config choices, typed key=value parsing, user-error exits without tracebacks."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from enum import Enum
from typing import Any, NoReturn


class Choice(str, Enum):
    """A string choice of a structured config, refused by Hydra when it is not a member; a member's value is its
    name (yaml files and checkpoints hold the plain string) and it compares and prints as that string."""

    @staticmethod
    def _generate_next_value_(name, start, count, last_values):  # as StrEnum (3.11+): a member's value is its name
        return name

    def __str__(self) -> str:
        return self.value

    @classmethod
    def check(cls, key: str, value) -> None:
        """Refuse ``value`` unless it is one of the choices, naming ``key`` and the choices."""
        if value not in set(cls):
            raise ValueError(f"{key} must be one of {', '.join(cls)}; got {value!r}")

    def __repr__(self) -> str:
        return repr(self.value)


class UserError(Exception):
    """A mistake in the user's input: printed as one line, exit code 2, no traceback."""


def require(ok: bool, message: str) -> None:
    """Raise `UserError` with ``message`` unless ``ok``."""
    if not ok:
        raise UserError(message)


def parse_kv(argv: list[str], spec: dict[str, tuple[Callable[[str], Any], Any]]) -> dict[str, Any]:
    """Parse ``key=value`` arguments against ``spec = {key: (type, default)}``."""
    out = {k: d for k, (_, d) in spec.items()}
    for arg in argv:
        if arg in ("-h", "--help"):
            raise UserError("arguments: " + " ".join(f"{k}=<{t.__name__}> (default {d!r})"
                                                     for k, (t, d) in spec.items()))
        if "=" not in arg:
            raise UserError(f"expected key=value, got {arg!r}; allowed keys: {sorted(spec)}")
        k, v = arg.split("=", 1)
        if k not in spec:
            raise UserError(f"unknown key {k!r}; allowed keys: {sorted(spec)}")
        typ = spec[k][0]
        try:
            out[k] = typ(v)
        except ValueError:
            raise UserError(f"{k} must be a {typ.__name__}, got {v!r}") from None
    return out


def parse_world(spec: str) -> dict[str, Any]:
    """``"n_obstacles=8,moving_targets=true"`` -> env overrides (numbers, true / false) for `make_env` to check."""
    out: dict[str, Any] = {}
    for kv in filter(None, spec.split(",")):
        k, eq, v = kv.partition("=")
        if not eq or not k:
            raise UserError(f"world takes key=value pairs separated by commas, got {kv!r}")
        if (low := v.strip().lower()) in ("true", "false"):
            out[k] = low == "true"
            continue
        try:
            out[k] = int(v) if v.lstrip("-").isdigit() else float(v)
        except ValueError:
            raise UserError(f"world: {k} takes a number or true/false, got {v!r}") from None
    return out


def fail(e: Exception, code: int = 2) -> NoReturn:
    """One line ``error: ...`` on stderr and exit ``code``; ``HYDRA_FULL_ERROR=1`` re-raises for the traceback."""
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        raise e
    print(f"error: {e}", file=sys.stderr)
    raise SystemExit(code)


def run_cli(main: Callable[[list[str]], int]) -> None:
    """Run `main(argv)`; user errors (UserError, ValueError) exit 2 with one line on stderr."""
    try:
        code = main(sys.argv[1:])
    except (UserError, ValueError) as e:
        fail(e)
    raise SystemExit(code)
