"""Can MADDPG's shared listener critic read its own listener's goal? (communication N=6, session 8)

    python experiments/maddpg_critic_probe.py

Fits a fresh critic of MADDPG's shape (every agent's observation and action through `JointInput`, the slot's
one-hot, a shared 2x64 MLP) by regression to the goal-specific part of each listener's distance (its distance to
its own goal minus its mean distance to the 3 landmarks) on replay batches of untrained, noisy play, and the same
with the listener's own goal colour appended (an oracle feature). Similar R^2 says the joint critic can look up
its own goal from the speaker's slots, so that lookup is not what stops MADDPG at N=6.
"""

from __future__ import annotations

import tempfile

import torch
from torchrl.modules import MultiAgentMLP

from smaddpg_trl.bench import _train_cfg
from smaddpg_trl.trainer import Trainer

N, LC = 6, 3


def main(steps: int = 3000) -> None:
    torch.manual_seed(0)
    torch.set_num_threads(1)
    cfg = _train_cfg(["scenario=communication", "algo=maddpg", f"scenario.n_agents={N}", "trainer.progress=false",
                      "trainer.warmup_frames=1000000000", "trainer.num_envs=256"])
    tr = Trainer(cfg, tempfile.mkdtemp())
    for _ in range(4):  # untrained, noisy play fills the replay buffers (no updates before the warm-up)
        tr.run_round()
    side = tr.sides["algo"]
    joint = side.algo.learners["agents"].critic.module[0]  # the critic's `JointInput` TensorDictModule

    def batch():
        b = side.rb.sample()
        x = joint(b.clone())["agents", "_critic_in"].detach()  # [B, N, F]
        colour = b["speaker", "observation"].reshape(b.shape[0], N, LC + 1)[..., :LC]  # each slot's goal colour
        # the listener observation ends with each landmark's [relative position (3), colour one-hot (3)]
        lm = b["agents", "observation"][..., -LC * (3 + LC):].reshape(b.shape[0], N, LC, 3 + LC)[..., :3]
        d = lm.norm(dim=-1)  # [B, N, LC] distances to the landmarks (distance_scale units)
        d_goal = torch.gather(d, 2, colour.argmax(-1, keepdim=True)).squeeze(-1)
        return x, -(d_goal - d.mean(-1)), colour

    width = batch()[0].shape[-1]
    for name, oracle in (("joint input + slot id (MADDPG's critic)", False), ("+ own goal colour (oracle)", True)):
        net = MultiAgentMLP(n_agent_inputs=width + (LC if oracle else 0), n_agent_outputs=1, n_agents=N,
                            centralized=False, share_params=True, depth=2, num_cells=64,
                            activation_class=torch.nn.ReLU)
        opt = torch.optim.Adam(net.parameters(), lr=1e-3)

        def fit_input(x, colour, oracle=oracle):
            return torch.cat([x, colour], -1) if oracle else x

        for _ in range(steps):
            x, y, colour = batch()
            loss = (net(fit_input(x, colour)).squeeze(-1) - y).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            x, y, colour = batch()
            mse = (net(fit_input(x, colour)).squeeze(-1) - y).pow(2).mean()
        print(f"{name}: MSE {mse:.5f}  R^2 {1 - mse / y.var():.3f}  (target variance {y.var():.4f})", flush=True)


if __name__ == "__main__":
    main()
