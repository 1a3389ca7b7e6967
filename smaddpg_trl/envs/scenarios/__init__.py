"""Scenario plug-ins: each `Scenario` subclass with a ``name`` in this package's modules registers itself; adding a
scenario is one file here and one yaml in ``conf/scenario/``."""

import importlib
import pkgutil

from .base import Group, InfoKey, Scenario

for _m in pkgutil.iter_modules(__path__):
    if _m.name != "base":
        importlib.import_module(f"{__name__}.{_m.name}")

SCENARIOS: dict[str, type[Scenario]] = Scenario.registry  # the registry itself: a user's subclass joins it

__all__ = ["SCENARIOS", "Group", "InfoKey", "Scenario"]
