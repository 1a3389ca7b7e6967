"""MADDPG (Lowe et al. 2017): decentralised actors and, for every agent, a centralised critic over every agent's
(masked, padded) observation and action, both sides included, trained on the task reward. The TD target's next
actions come from every agent's target policy (`GroupLearner.update` with the peers); the actor's gradient is
∇_{a_i} Q_i through its own action only, the other groups' actions coming from the replay buffer."""

from __future__ import annotations

from dataclasses import dataclass

from .base import AlgoConfig, Algorithm, register


@dataclass
class MADDPGConfig(AlgoConfig):
    name: str = "maddpg"
    ego_critic: bool = False
    """Agent-centric joint critic input (`JointInput`'s ``rotate``): slot i's copy lists its group's slots (and its
    paired group's) from slot i on, so a critic shared by the slots reads its own agent at fixed inputs. False in the
    schema so that stored runs keep their layout; conf/algo/maddpg.yaml turns it on."""


@register
class MADDPG(Algorithm):
    config_class = MADDPGConfig
    centralised = True
