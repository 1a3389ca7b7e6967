"""MADDPG: decentralised actors, a centralised critic per slot over every slot's (masked, padded)
observation and action in the group (Lowe et al. 2017), trained on the task reward."""

from __future__ import annotations

from dataclasses import dataclass

from ..config import AlgoConfig
from .base import Algorithm, register


@dataclass
class MADDPGConfig(AlgoConfig):
    name: str = "maddpg"


@register
class MADDPG(Algorithm):
    name = "maddpg"
    config_class = MADDPGConfig
    centralised = True
