"""MADDPG (Lowe et al. 2017): decentralised actors, and for every agent a centralised critic over every
agent's (masked, padded) observation and action — all the groups of the env, its own side's (speaker and
listeners) and the opponents' (deception's adversary or cooperators) — trained on the task reward. The TD
target's next actions come from every agent's target policy, the opponents' included (`GroupLearner.update`
with the trainer's peers). The actor's gradient is grad_{a_i} Q_i, through its own action only (`JointInput`'s
per-slot copies): the other groups' actions come from the replay buffer, as in the paper; the other slots of
its own group carry the current policy's actions (DDPGLoss acts for the whole group), detached."""

from __future__ import annotations

from dataclasses import dataclass

from .base import AlgoConfig, Algorithm, register


@dataclass
class MADDPGConfig(AlgoConfig):
    name: str = "maddpg"
    ego_critic: bool = False
    """Agent-centric joint critic input (`JointInput`'s ``rotate``): slot i's copy lists its group's slots, and those
    of the group paired with it slot by slot, from slot i on, so that a critic shared by the slots reads its own
    agent at fixed inputs (with it off it must route them by the one-hot slot index). Every agent's observation and
    action still enters every critic (Lowe et al.). False here so that a run saved before the option keeps its
    layout; conf/algo/maddpg.yaml turns it on."""


@register
class MADDPG(Algorithm):
    name = "maddpg"
    config_class = MADDPGConfig
    centralised = True
