"""Algorithm plug-ins: every module in this package registers one `Algorithm` subclass."""

import importlib
import pkgutil

from .base import ALGOS, Algorithm, GroupLearner, RoundInfo, register

for _m in pkgutil.iter_modules(__path__):
    if _m.name != "base":
        importlib.import_module(f"{__name__}.{_m.name}")

__all__ = ["ALGOS", "Algorithm", "GroupLearner", "RoundInfo", "register"]
