"""The collision-free training recipe (``flight=collision_free``; ``flight=paper``, the default, is off): an RVO
safety filter (`scripted.Teacher`) labels the UAVs' commands and flies them in a share of the envs; the actors
imitate the labels (TD3+BC's scaling); transitions that end in contact or in a critical zone are replayed more
often; the filter's corrections may cost the stored reward."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from .cli import Choice
from .modules.fused import masked_mean

TeacherKind = Choice("TeacherKind", {"none": "none", "rvo": "rvo"})
Label = Choice("Label", {k: k for k in ("greedy", "executed", "goal", "return")})

NEAR_MISS = "near_miss_priority"  # the stored key of a transition's sampling priority


@dataclass
class Imitation:
    """One side's imitation of the teacher's labels."""

    teacher_weight: float = 0.0
    """Weight of ``|mean Q| · |μ(o) − a_teacher|²`` in a mobile group's actor loss; 0: plain DDPG."""
    teacher_intervention_weight: float = 1.0
    """Weight of a sample whose command the filter changed, against 1 for the others (a weighted mean)."""


@dataclass
class FlightConfig:
    teacher: TeacherKind = TeacherKind.none
    """``rvo``: the RVO safety filter runs inside training as a teacher (`scripted.Teacher`)."""
    teacher_label: Label = Label.greedy
    """What the actors imitate: the filter on the actor's ``greedy`` command, on the ``executed`` (noisy) one, on
    straight flight at the observed ``goal``, or ``return`` (greedy inside the goal's arrival radius, goal outside)."""
    teacher_envs: float = 0.5
    """Share of a round's envs that fly the filtered command (the rest fly the policy's own and are labelled)."""
    teacher_margin: float = 1.0
    """Clearance (m) the teacher's filter keeps beyond contact."""
    teacher_horizon: float = 10.0
    """How far ahead (s) the teacher's filter looks for collisions."""
    intervention_cost: float = 0.0
    """The cooperators learn from reward − ``c · |f(a) − a|``, the filter's correction (a shield's penalty); 0: off."""
    near_miss_priority: float = 1.0
    """A transition ending with a UAV in contact or a critical zone is drawn this many times as often (1: uniform)."""
    algo: Imitation = field(default_factory=Imitation)  # the cooperators' side
    adversary_algo: Imitation = field(default_factory=Imitation)


def checks(f) -> list[tuple[bool, str, str, object]]:
    """(ok, key, allowed range, value) of ``flight``'s ranges."""
    taught = f.teacher != TeacherKind.none
    out = [(0.0 <= f.teacher_envs <= 1.0, "teacher_envs", "in [0, 1]", f.teacher_envs),
           (f.teacher_margin >= 0, "teacher_margin", ">= 0 (metres)", f.teacher_margin),
           (f.teacher_horizon > 0, "teacher_horizon", "> 0 (seconds)", f.teacher_horizon),
           (f.near_miss_priority >= 1, "near_miss_priority", ">= 1", f.near_miss_priority),
           (f.intervention_cost >= 0, "intervention_cost", ">= 0", f.intervention_cost),
           (f.intervention_cost == 0 or taught, "intervention_cost",
            "0 unless flight.teacher is set (the filter measures the intervention)", f.intervention_cost)]
    for side in ("algo", "adversary_algo"):
        w, c = getattr(f, side).teacher_weight, getattr(f, side).teacher_intervention_weight
        out += [(w >= 0, f"{side}.teacher_weight", ">= 0", w),
                (w == 0 or taught, f"{side}.teacher_weight",
                 "0 unless flight.teacher is set (it imitates the teacher's labels)", w),
                (c > 0, f"{side}.teacher_intervention_weight", "> 0", c),
                (c == 1 or w > 0, f"{side}.teacher_intervention_weight",
                 "1 unless teacher_weight > 0 (it weighs the imitation term's samples)", c)]
    return out


def flagged(im: Imitation) -> bool:
    """The imitation term reads which commands the filter changed (``teacher_intervened``)."""
    return im.teacher_intervention_weight != 1


def imitation_loss(actor, batch, group: str, im: Imitation) -> torch.Tensor:
    """|μ(o) − a_teacher|² averaged over the active slots, flagged ones weighted as configured."""
    pi = actor(batch.select(*actor.in_keys)).get((group, "action"))  # a new TensorDict: the batch is untouched
    err = (pi - batch.get((group, "teacher_action"))).pow(2).sum(-1)
    mask = batch.get((group, "mask"))
    c = im.teacher_intervention_weight
    if c != 1:  # select, not multiply: a padded slot may hold non-finite values
        w = torch.where(mask, torch.where(batch.get((group, "teacher_intervened")), c, 1.0), 0.0)
        return torch.where(mask, err * w, 0.0).sum() / w.sum().clamp_min(1e-12)
    return masked_mean(err, mask)

