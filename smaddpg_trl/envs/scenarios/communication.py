"""`communication` — cooperative communication (MPE ``simple_speaker_listener``) in 3D, N listeners.

A body-less speaker sees every listener's goal colour and sends each a ``message_dim`` message; the listeners
(``agents``) see every landmark's position and colour and their message, not their goal. A listener's reward is
MPE's −d(listener, goal) / distance_scale (linear, not MPE's square; no safety terms, as in MPE), plus eq. 18's r_a
inside the arrival radius where ``arrival_reward``; the speaker gets the listeners' mean. ``speaker_per_listener``
gives the speaker one slot per listener: slot i sees listener i's goal colour, sends listener i's message and gets
listener i's reward (MPE's one speaker and one listener, N times: credit per channel, an observation that does not
grow with N). Success: the fraction of listeners within r_uav + r_aim of their goal.

The training preset (``conf/scenario/communication.yaml``, every algorithm) is the per-listener speaker on MPE's
distance-only reward (``scenario=communication_arrival`` adds r_a); a config naming neither means one speaker, r_a."""

from __future__ import annotations

import torch

from ..world import World
from .base import Group, InfoKey, Scenario


class Communication(Scenario):
    name = "communication"
    # with safety terms, listeners sharing a landmark would be fined for being right (pseudo-collisions)
    defaults = {"n_obstacles": 2, "safety_terms": False}
    unique_targets = False  # several listeners may have the same goal landmark
    info_keys = (InfoKey("goal_dist"),  # m: the listeners' mean distance to their own goals
                 InfoKey("goal_nearest", log=False))  # the listener is nearest its own goal
    global_context = "speaker"  # SMADDPG's global network reads the speaker's per-listener slots too
    extra_defaults = {"n_landmarks": 3, "message_dim": 3, "arrival_reward": True, "speaker_per_listener": False}

    def __init__(self, cfg, max_agents):
        super().__init__(cfg, max_agents)
        self.Lc, self.dc = self.params["n_landmarks"], self.params["message_dim"]
        self.per_listener = self.params["speaker_per_listener"]

    def n_landmarks(self) -> int:
        return self.Lc

    def landmark_count(self, n_agents):
        return torch.full_like(n_agents, self.Lc)

    def groups(self) -> list[Group]:
        listener = self.flight_obs_dim() + self.dc + self.Lc * (3 + self.Lc)
        if self.per_listener:  # one speaker slot per listener channel, active with its listener
            speaker = Group("speaker", self.M, self.Lc + 1, action_dim=self.dc, mobile=False, mask_like="agents")
        else:
            speaker = Group("speaker", 1, self.M * (self.Lc + 1), action_dim=self.M * self.dc, mobile=False)
        return [Group("agents", self.M, listener, personality=True, obs_masked=True), speaker]

    def scripted_targets(self, env, td, assign) -> torch.Tensor:
        return env.state["goal"].T  # [B, M]: the oracle (what a perfect speaker would name)

    def scripted_others(self, env, td, fly) -> None:
        """The scripted speaker names each listener's goal colour (one-hot code per listener)."""
        B, M, Lc, dc = env.batch_size[0], env.M, self.Lc, self.dc
        msg = torch.nn.functional.one_hot(env.state["goal"].T, max(Lc, dc))[..., :dc].float()
        # [B, M, dc] (a slot per listener) or [B, 1, M * dc] (one speaker)
        td["speaker", "action"] = msg.reshape(B, M if self.per_listener else 1, -1) * 2 - 1

    def reset(self, world: World, n_agents: torch.Tensor, n_landmarks: torch.Tensor):
        pos = self.separated_layout(world)
        u = torch.rand(self.M, world.B, device=world.device, generator=world.gen)
        goal = (u * n_landmarks).long().clamp(max=self.Lc - 1)  # uniform over the active landmarks
        return pos, {"goal": goal, "message": torch.zeros(self.dc, self.M, world.B, device=world.device)}

    def extra_commands(self, world, state, actions):
        # speaker action [B, 1, M * dc] -> message per listener [dc, M, B]
        state["message"] = actions["speaker"].reshape(world.B, self.M, self.dc).permute(2, 1, 0)

    def _goal_dist(self, world, state):
        vec = world.vec_to(self.agents, world.landmarks, state["goal"])
        return (vec * vec).sum(0).sqrt()  # [M, B]

    def observe(self, world, state, goal_vec):
        M, c, B, Lc = self.M, self.cfg, world.B, self.Lc
        rel = world.rel_to(slice(0, M), world.landmarks) / c.distance_scale  # [3, M, L, B]
        colours = torch.eye(Lc, device=world.device).view(Lc, 1, Lc, 1).expand(Lc, M, Lc, B)
        lm = torch.cat([rel, colours], 0).permute(1, 2, 0, 3).reshape(M, -1, B).transpose(0, 1)  # per landmark
        mask = world.act[self.agents]  # [M, B]
        agents = self.to_obs(*self.flight_feats(world, self.agents, goal_vec), state["message"], lm, mask=mask)
        goal_colour = (state["goal"].unsqueeze(0) == torch.arange(Lc, device=world.device).view(Lc, 1, 1)).float()
        speaker = torch.cat([goal_colour * mask, mask.unsqueeze(0)], 0)  # [Lc + 1, M, B]: slot i, listener i's
        if not self.per_listener:  # one speaker: every listener slot's goal colour and presence in turn
            speaker = speaker.transpose(0, 1).reshape(-1, 1, B)
        return {"agents": agents, "speaker": speaker}

    def rewards(self, world, state, goal_dist):
        c = self.cfg
        d = self._goal_dist(world, state)
        task = -d / c.distance_scale
        if self.params["arrival_reward"]:  # the paper's eq. 18 beside MPE's distance term
            task = task + c.r_arr * (d <= c.d_aim).float()
        # per-listener speaker: slot i gets listener i's term; else the one speaker the listeners' mean
        speaker = task if self.per_listener else self.masked_mean(task, world.act[self.agents])
        listener = task + world.safety_reward(self.agents) if c.safety_terms else task
        return {"agents": listener, "speaker": speaker}

    def info(self, world, state):
        d = self._goal_dist(world, state)
        act = world.act[self.agents]
        nearest = world.nearest_landmark()[self.agents]  # [M, B]: each listener's nearest landmark
        return {"success": self.masked_mean((d <= self.cfg.d_aim).float(), act), "goal_dist": self.masked_mean(d, act),
                "goal_nearest": self.masked_mean((nearest == state["goal"]).float(), act),
                **self.safety_counts(world)}

    def true_targets(self, td, group):
        """Each listener's goal landmark [B, M], read from the speaker's per-listener goal colours."""
        if group != "agents":
            return None
        obs = td.get(("speaker", "observation"))
        return obs.reshape(obs.shape[0], self.M, self.Lc + 1)[..., : self.Lc].argmax(-1)

    def landmark_flags(self, world, state) -> dict[str, torch.Tensor]:
        return {"color": torch.eye(self.Lc, device=world.device).expand(world.B, -1, -1)}
