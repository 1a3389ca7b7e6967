"""The DDPG family: `GroupLearner`, one TensorDict group's DDPG learner (its `update` is the whole DDPG step), and
the `Algorithm` plug-in owning a side's learners (which reward each learns from, whether its critic is centralised,
what happens around the updates). A new algorithm is one file here (`@register`) and one yaml in ``conf/algo/``."""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass

import torch
from omegaconf import MISSING
from tensordict import TensorDictBase
from torchrl.modules import AdditiveGaussianModule

from ..cli import Choice
from ..flight import Imitation, flagged, imitation_loss
from ..modules.fused import ddpg_losses, layers, masked_mean, mlp, soft_update
from ..modules.local import make_actor, make_critic, make_ddpg_loss, obs_keys
from ..modules.sets import ego_groups


class Backend(Choice):
    """How a group's losses are computed; every backend gives `DDPGLoss`'s numbers (to float rounding)."""

    auto = "auto"  # fused, and compiled at a minibatch of >= COMPILE_BATCH
    fused = "fused"  # `modules.fused`: batched matmuls on DDPGLoss's own tensors
    compiled = "compiled"  # the fused losses and their backward through torch.compile
    torchrl = "torchrl"  # DDPGLoss itself (the reference)


COMPILE_BATCH = 512  # `Backend.auto` compiles from this minibatch size on (where the warm-up pays)


@dataclass
class AlgoConfig:
    """Hyper-parameters shared by the DDPG family (Table 1's values unless the yaml says why)."""

    name: str = MISSING
    lr: float = 1e-3
    gamma: float = 0.95
    tau: float = 0.01
    batch_size: int = 1024
    hidden: int = 64
    depth: int = 2
    reward_scale: float = 0.1
    sigma_init: float = 0.3
    sigma_end: float = 0.05
    buffer_size: int = 200_000
    max_grad_norm: float | None = None
    share_params: bool = False
    """One actor and one critic shared by a group's slots (a shared joint critic also reads the slot's index)."""
    backend: Backend = Backend.auto
    """The losses' implementation, chosen once when the learner is built."""
    policy_ema: float | None = None
    """Rate of a parameter average (SoftUpdate's rule) greedy acting uses, smoothing a noisy actor; null: off."""
    action_reg: float = 0.0
    """Weight of the mean squared pre-tanh action in the actor loss (Lowe et al.'s code: 1e-3): it keeps an actor
    from saturating its tanh, where the critic's gradient no longer reaches it."""

    @staticmethod
    def checks(a) -> list[tuple[bool, str, str, object]]:
        """(ok, key, allowed range, value) for the ranges a schema cannot express; a subclass adds its own."""
        return [(a.lr > 0, "lr", "> 0", a.lr), (0 < a.gamma <= 1, "gamma", "in (0, 1]", a.gamma),
                (0 < a.tau <= 1, "tau", "in (0, 1]", a.tau), (a.batch_size > 0, "batch_size", "> 0", a.batch_size),
                (a.reward_scale > 0, "reward_scale", "> 0", a.reward_scale),
                (a.buffer_size >= a.batch_size, "buffer_size", f">= batch_size ({a.batch_size})", a.buffer_size),
                (a.policy_ema is None or 0 < a.policy_ema <= 1, "policy_ema", "null or in (0, 1]", a.policy_ema),
                (a.action_reg >= 0, "action_reg", ">= 0", a.action_reg)]


def backend_of(cfg: AlgoConfig) -> str:
    """``cfg.backend`` with ``auto`` resolved: ``fused``, ``compiled`` or ``torchrl``."""
    if cfg.backend == Backend.auto:
        return "compiled" if cfg.batch_size >= COMPILE_BATCH else "fused"
    return Backend(cfg.backend).value


ALGOS: dict[str, type[Algorithm]] = {}


def register(cls):
    """Add an `Algorithm` to `ALGOS` under its config's ``name``."""
    cls.name = cls.config_class.name
    ALGOS[cls.name] = cls
    return cls


def actor_entries(loss_state: dict) -> dict:
    """The entries of a loss state dict that acting reads (the actor's parameters)."""
    return {k: v for k, v in loss_state.items() if k.startswith("actor_network_params")}


def load_actor(lr: GroupLearner, stored: dict, ema: list | None = None) -> None:
    """Load a learner's actor from a loss state dict that may hold nothing else (`checkpoint.export_policy`)."""
    missing = [k for k in actor_entries(lr.loss.state_dict()) if k not in stored]
    if missing:
        raise ValueError(f"the checkpoint has no actor parameters {missing[0]!r}")
    lr.loss.load_state_dict(stored, strict=False)
    lr.load_ema(ema)


def pad_slots(current: dict, stored: dict) -> dict:
    """``stored`` state-dict tensors with fewer agent slots (leading dim) than ``current``'s, padded from it."""
    out = {}
    for k, v in stored.items():
        cur = current.get(k)
        if (torch.is_tensor(v) and cur is not None and v.dim() == cur.dim() >= 1 and v.shape[1:] == cur.shape[1:]
                and v.shape[0] < cur.shape[0]):
            v = torch.cat([v.to(cur), cur[v.shape[0]:]])
        out[k] = v
    return out


class GroupLearner:
    """DDPG learner of one group: actor and critic (per slot or shared), `DDPGLoss` masked by the group's mask,
    soft-updated targets, Adam and Gaussian exploration. ``centralised``: MADDPG's critic over every agent of every
    group. ``imitation`` (`flight.Imitation`): the actor also imitates the training teacher's labels."""

    def __init__(self, cfg: AlgoConfig, env, group: str, *, reward_key: str = "reward", centralised: bool = False,
                 device: torch.device, total_steps: int, imitation: Imitation | None = None):
        act_spec = env.full_action_spec[group, "action"]
        (n, obs_dim), act_dim = env.full_observation_spec[group, "observation"].shape[-2:], act_spec.shape[-1]
        self.group, self.cfg, self.reward_key = group, cfg, reward_key
        self.spec = next(g for g in env.groups if g.name == group)
        self.imitation = imitation if imitation is not None and imitation.teacher_weight > 0 and self.spec.mobile \
            else None
        self.teach = self.imitation is not None  # (`scripted.Teacher` labels this group's commands too)
        self.joint = list(env.groups) if centralised else [self.spec]
        joint = self.joint if centralised else None
        kw = dict(action_dim=act_dim, hidden=cfg.hidden, depth=cfg.depth, group=group, device=device,
                  sets=self.spec.sets, relate=self.spec.relate, share_params=bool(cfg.share_params))
        self.actor = make_actor(obs_dim, n, **kw)
        ego = centralised and bool(getattr(cfg, "ego_critic", False))  # MADDPGConfig's, read by name
        self.critic = make_critic(obs_dim, n, joint=joint, ego=ego, **kw)
        self.loss = make_ddpg_loss(self.actor, self.critic, gamma=cfg.gamma, group=group, reward_key=reward_key)
        self.losses = ddpg_losses(backend_of(cfg), self.loss, self.actor, self.critic, self.spec, joint, reward_key,
                                  cfg.gamma, slot_ids=bool(cfg.share_params) and n > 1,
                                  rotate=ego_groups(self.joint, group) if ego else None)
        self.actor_params = list(self.loss.actor_network_params.values(True, True))
        self.critic_params = list(self.loss.value_network_params.values(True, True))
        self._targets = [*self.loss.target_actor_network_params.values(True, True),
                         *self.loss.target_value_network_params.values(True, True)]  # in the sources' order
        self._sources = self.actor_params + self.critic_params  # the tensors the targets follow, in their order
        self.ema = self.loss.actor_network_params.detach().clone() if cfg.policy_ema else None
        self._ema = list(self.ema.values(True, True)) if self.ema is not None else []
        self.opt_actor = torch.optim.Adam(self.actor_params, lr=cfg.lr, fused=True)
        self.opt_critic = torch.optim.Adam(self.critic_params, lr=cfg.lr, fused=True)
        self.noise = AdditiveGaussianModule(act_spec, sigma_init=cfg.sigma_init, sigma_end=cfg.sigma_end, device=device,
                                            annealing_num_steps=max(total_steps, 1), action_key=(group, "action"))
        self.central: list = []  # SMADDPG's `CentralSync`s, applied after every step over the ``active`` slots
        self.active: torch.Tensor | None = None

    def update(self, batch: TensorDictBase, peers: dict) -> dict[str, torch.Tensor]:
        """One DDPG step on a minibatch; the detached losses. ``peers``: group -> `GroupLearner`, both sides'."""
        g = self.group
        for h in self.joint:  # MADDPG: the TD target's other next actions come from the other target policies
            if h.name != g:
                peers[h.name].target_act(batch.get("next"))
        # critic: (Q(o, a) − r − γ Q'(o', μ'(o')))², actor: −Q(o, μ(o)) through a detached critic
        loss_actor, loss_value = self.losses(batch, self.cfg.reward_scale)
        extra = {}
        if self.imitation is not None:  # the flight extension: imitate the teacher's label (TD3+BC's scaling)
            bc = imitation_loss(self.actor, batch, g, self.imitation)
            extra[f"{g}/loss_teacher"] = bc.detach()
            loss_actor = loss_actor + self.imitation.teacher_weight * loss_actor.detach().abs() * bc
        if self.cfg.action_reg:  # MPE's p_reg: the pre-tanh action² over the group's active slots
            pre = self.pre_action(batch)
            loss_actor = loss_actor + self.cfg.action_reg * masked_mean(pre.pow(2).mean(-1), batch.get((g, "mask")))
        self.opt_actor.zero_grad(set_to_none=True)
        self.opt_critic.zero_grad(set_to_none=True)
        (loss_actor + loss_value).backward()  # the actor loss leaves the critic alone: one backward serves both
        if self.cfg.max_grad_norm:
            torch.nn.utils.clip_grad_norm_(self.actor_params, self.cfg.max_grad_norm)
            torch.nn.utils.clip_grad_norm_(self.critic_params, self.cfg.max_grad_norm)
        self.opt_actor.step()
        self.opt_critic.step()
        soft_update(self._targets, self._sources, self.cfg.tau)  # θ' ← (1 − τ) θ' + τ θ
        if self._ema:
            soft_update(self._ema, self.actor_params, self.cfg.policy_ema)
        for sync in self.central:  # SMADDPG: θ_i ↔ θ_N, eqs. 8-9 (Alg. 1 lines 22-25)
            sync(self.active)
        return {f"{g}/loss_actor": loss_actor.detach(), f"{g}/loss_value": loss_value.detach(), **extra}

    def keys(self) -> list:
        """What the replay buffer keeps for this learner."""
        out = []
        for h in self.joint:
            obs = obs_keys(h.name, h.sets)
            out += [*obs, (h.name, "action"), (h.name, "mask"), *[("next", *k) for k in obs], ("next", h.name, "mask")]
        if self.imitation is not None:
            out.append((self.group, "teacher_action"))
            if flagged(self.imitation):
                out.append((self.group, "teacher_intervened"))
        return out + [("next", self.group, self.reward_key)]

    @torch.no_grad()
    def target_act(self, td: TensorDictBase) -> TensorDictBase:
        """The target policy's action, written into ``td``."""
        with self.loss.target_actor_network_params.to_module(self.actor):
            return self.actor(td)

    def pre_action(self, td: TensorDictBase, params=None) -> torch.Tensor:
        """The actor's output before its tanh [*, n, a]; ``params``: the policy average (None: the actor's own)."""
        if self.spec.sets:
            with params.to_module(self.actor) if params is not None else nullcontext():
                return self.actor.module.net(*(td.get(k) for k in self.actor.in_keys))
        # the stacked weights through `fused.mlp`: the module's numbers bit for bit, without its overhead
        w = layers(params if params is not None else self.loss.actor_network_params)
        obs = td.get((self.group, "observation"))  # [*, n, d]
        if w[0][0].dim() == 2:  # one network shared by the slots
            return mlp(w, obs)
        x = obs.movedim(-2, 0)  # per-slot weights [n, out, in]: the agent dim leads
        z = mlp(w, x.reshape(x.shape[0], -1, x.shape[-1]))
        return z.reshape(*x.shape[:-1], z.shape[-1]).movedim(0, -2)

    @torch.no_grad()
    def act(self, td: TensorDictBase, explore: bool) -> TensorDictBase:
        td.set((self.group, "action"), torch.tanh(self.pre_action(td, None if explore else self.ema)))
        return self.noise(td) if explore else td

    STATE = ("loss", "opt_actor", "opt_critic", "noise")  # what a checkpoint keeps, besides the policy average

    def state_dict(self) -> dict:
        out = {k: getattr(self, k).state_dict() for k in self.STATE}
        if self.ema is not None:
            out["policy_ema"] = [t.clone() for t in self._ema]
        return out

    def load_state_dict(self, state: dict) -> None:
        for k in self.STATE:
            getattr(self, k).load_state_dict(state[k])
        self.load_ema(state.get("policy_ema"))

    def load_ema(self, src: list | None) -> None:
        """The policy average from a checkpoint; without one stored, it starts from the loaded actor."""
        if self.ema is not None:
            torch._foreach_copy_(self._ema, [t.detach().to(e) for t, e in zip(src or self.actor_params, self._ema)])


@dataclass
class RoundInfo:
    """A side's round for `end_round`: the env output at its assign step, the targets chosen then [B, n], each
    episode's task return [B] and scale [B], each slot's task return (R^seq) and flight return (eq. 20) [B, n]."""

    decision: TensorDictBase | None
    targets: torch.Tensor | None
    returns: torch.Tensor
    n_agents: torch.Tensor
    slot_task: torch.Tensor | None = None
    slot_flight: torch.Tensor | None = None


class Algorithm:
    """Plug-in interface: a subclass sets ``config_class`` and overrides the hooks it needs. ``start_group`` > 1: each
    start state is run that many times a round; ``needs_personality``: it assigns ``target_group``'s personality."""

    name: str = ""
    config_class: type = AlgoConfig
    centralised: bool = False
    start_group: int = 1
    needs_personality: bool = False
    target_group: str | None = None

    @classmethod
    def supports(cls, groups: list) -> str | None:
        """Why this algorithm cannot learn these `Group`s of one side, or None if it can."""
        if cls.needs_personality and not any(g.personality for g in groups):
            return (f"{cls.name} assigns targets, but none of the groups {[g.name for g in groups]} takes a "
                    f"personality action")
        return None

    def __init__(self, cfg: AlgoConfig, env, groups: list[str], device: torch.device, total_steps: int,
                 imitation: Imitation | None = None):
        self.cfg, self.groups, self.device = cfg, groups, device
        self.learners = {g: GroupLearner(cfg, env, g, reward_key=self.reward_key(g), centralised=self.centralised,
                                         device=device, total_steps=total_steps, imitation=imitation)
                         for g in groups}
        self.peers: dict[str, GroupLearner] = dict(self.learners)

    def connect(self, learners: dict[str, GroupLearner]) -> None:
        """Every side's learners, by group."""
        self.peers = dict(learners)

    def reward_key(self, group: str) -> str:
        """The reward a group's critic learns from."""
        return "reward"

    def loss_keys(self) -> list[str]:
        """Names of the losses `update` and `end_round` report (metrics.csv columns)."""
        return [f"{g}/{k}" for g, lr in self.learners.items()
                for k in ("loss_actor", "loss_value") + (("loss_teacher",) if lr.teach else ())]

    def taught(self) -> bool:
        return any(lr.teach for lr in self.learners.values())

    def diag_keys(self) -> list[str]:
        """Names of the diagnostics `end_round` reports besides losses (metrics.csv columns)."""
        return []

    def keys(self) -> list:
        """Replay-buffer keys the updates read."""
        return [k for lr in self.learners.values() for k in lr.keys()]

    def begin_round(self, td: TensorDictBase) -> None:
        """After the reset of a round."""

    def choose_targets(self, td: TensorDictBase, explore: bool) -> torch.Tensor | None:
        """Personality actions of ``target_group`` [B, n] at the assign step; None: the env's default."""
        return None

    def act(self, td: TensorDictBase, explore: bool) -> TensorDictBase:
        for lr in self.learners.values():
            td = lr.act(td, explore)
        return td

    def update(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        return {k: v for lr in self.learners.values() for k, v in lr.update(batch, self.peers).items()}

    def end_round(self, info: RoundInfo) -> dict[str, torch.Tensor]:
        """After the episodes of a round end."""
        return {}

    def step_exploration(self) -> None:
        for lr in self.learners.values():
            lr.noise.step()

    def parameters(self) -> list[torch.Tensor]:
        """Every trained tensor (the NaN/Inf guard checks them)."""
        return [p for lr in self.learners.values() for p in lr.actor_params + lr.critic_params]

    def finite(self) -> torch.Tensor:
        return torch.stack([p.isfinite().all() for p in self.parameters()]).all()

    def state_dict(self) -> dict:
        return {"name": self.name, "learners": {g: lr.state_dict() for g, lr in self.learners.items()}}

    def load_state_dict(self, state: dict) -> None:
        if state.get("name") != self.name:
            raise ValueError(f"checkpoint holds algorithm {state.get('name')!r}, this run uses {self.name!r}")
        for g, lr in self.learners.items():
            lr.load_state_dict(state["learners"][g])

    def load_policy(self, state: dict) -> None:
        """Load the actors into learners built for more agent slots than the run had: with no central parameters to
        start new slots from, only where no actor's shape changed (a shared one's does not; a critic is not needed)."""
        for g, lr in self.learners.items():
            stored = actor_entries(state["learners"][g]["loss"])
            if any(v.shape != stored[k].shape for k, v in lr.loss.state_dict().items() if k in stored):
                raise ValueError(f"{self.name} has no central parameters to start agent slots beyond the trained "
                                 f"ones from (group {g!r}): evaluate it at n_agents <= the run's max_agents")
            load_actor(lr, stored, state["learners"][g].get("policy_ema"))
