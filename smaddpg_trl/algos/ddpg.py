"""DDPG: independent learners — each agent slot has its own actor and a local critic Q(o_i, a_i), trained on the
scenario's task reward; no assignment (each UAV's goal vector points at its nearest target, eq. 16)."""

from __future__ import annotations

from dataclasses import dataclass

from .base import AlgoConfig, Algorithm, register


@dataclass
class DDPGConfig(AlgoConfig):
    name: str = "ddpg"


@register
class DDPG(Algorithm):
    config_class = DDPGConfig
