"""The flight extension's near-miss replay (``flight.near_miss_priority=k``): a transition after which some UAV is in
contact or inside a critical zone is stored with priority k, every other with 1, and the cooperators' minibatches draw
them in that proportion (`StoredPrioritySampler`, alpha 1); a buffer refilled from its saved state draws alike."""

from __future__ import annotations

import torch
from tensordict import TensorDict

from smaddpg_trl.flight import NEAR_MISS
from smaddpg_trl.trainer import Trainer

from .helpers import cfg

K = 5.0
PLAN = ["scenario=planning", "algo=smaddpg", "scenario.n_agents=3", "scenario.world.n_obstacles=4",
        "scenario.world.max_steps=25", "trainer.warmup_frames=100000000", f"flight.near_miss_priority={K}"]


def test_near_misses_are_stored_with_their_priority_and_drawn_that_much_more_often(tmp_path):
    tr = Trainer(cfg(*PLAN), tmp_path)
    side = tr.sides["algo"]
    # one step by hand: fly every UAV at the first obstacle, so some envs end the step in a critical zone
    td = tr.env.reset(TensorDict({"n_agents": torch.full((tr.B,), 3)}, batch_size=[tr.B]))
    pos, obst = td["agents", "position"], td["obstacles", "position"][:, :1]
    td.set(("agents", "action"), (obst - pos) / (obst - pos).norm(dim=-1, keepdim=True))
    td = tr.env.step(td)
    nxt = td["next"]
    hit = (nxt["collisions"] + nxt["pseudo_collisions"]).squeeze(-1) > 0
    tr.store(td)
    stored = side.rb.storage[: tr.B]
    assert torch.equal(stored[NEAR_MISS], 1.0 + (K - 1.0) * hit.float())  # 5 after a near miss, 1 otherwise

    # a round of exploring flights: the share of near misses in the minibatches is k h / (k h + 1 - h)
    tr.run_round()
    data = side.rb.storage[: len(side.rb)]
    h = (data[NEAR_MISS] > 1).float().mean().item()
    assert 0.002 < h < 0.5, h  # both kinds are there to draw (near misses are rare: ~1% of exploring steps here)
    draws = torch.cat([side.rb.sample()[NEAR_MISS] > 1 for _ in range(100)]).float()
    want = K * h / (K * h + 1 - h)
    assert abs(draws.mean().item() - want) < 4 * (want * (1 - want) / draws.numel()) ** 0.5, (draws.mean(), want, h)
    assert draws.mean().item() > 3 * h  # far from uniform

    # a refilled buffer (a resume) draws the same minibatch from the same RNG state
    again = Trainer(cfg(*PLAN), tmp_path / "b")
    again.sides["algo"].load_buffer_state(side.buffer_state())
    rng = torch.get_rng_state()
    a = side.rb.sample()
    torch.set_rng_state(rng)
    b = again.sides["algo"].rb.sample()
    assert (a == b).all()


def test_uniform_replay_is_the_default_and_stores_no_priority(tmp_path):
    tr = Trainer(cfg(*PLAN[:-1]), tmp_path)
    tr.run_round()
    side = tr.sides["algo"]
    assert type(side.rb).__name__ == "TensorDictReplayBuffer"
    assert NEAR_MISS not in side.rb.storage[:1].keys()
