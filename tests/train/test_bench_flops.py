"""`bench.update_gflop` — the FLOP count behind `bench update` / `bench train`'s matmul-rate share — against the
networks' matmuls counted by hand."""

from __future__ import annotations

import pytest

from smaddpg_trl.bench import update_gflop
from smaddpg_trl.trainer import Trainer

from .helpers import cfg


@pytest.mark.parametrize("share", [True, False])
def test_one_update_is_the_ddpg_matmuls_counted_by_hand(tmp_path, share):
    # planning has one group (the UAVs): a per-slot or shared actor d -> h -> h -> a (tanh) and a local critic
    # [o, a] -> h -> h -> 1, the critic's first layer split (W_o o computed once for the value and actor losses)
    c = cfg("scenario=planning", "algo=ddpg", f"algo.share_params={str(share).lower()}", "algo.hidden=16",
            "algo.batch_size=32", "algo.backend=fused")
    tr = Trainer(c, str(tmp_path))
    tr.run_round()
    (g,) = [g for g in tr.env.groups if g.name == "agents"]
    n, d, a, h, b = g.size, g.obs_dim, g.action_dim, 16, 32
    actor = d * h + h * h + h * a  # multiply-adds of one sample's forward
    forward = (actor                        # target actor at o'
               + (d + a) * h + h * h + h    # target critic at [o', mu'(o')]
               + d * h + a * h + h * h + h  # critic at [o, a]: W_o o (kept) + W_a a
               + actor                      # actor at o
               + a * h + h * h + h)         # critic at [o, mu(o)]: the kept W_o o + W_a mu(o)
    value_back = h + h + h * h + h * h + (d + a) * h  # weight and input grads of the two upper layers, W_o and W_a
    actor_back = (h + h * h + a * h                   # d Q / d mu through the (detached) critic
                  + h * a + h * a + h * h + h * h + d * h)  # the actor's weight grads and inner input grads
    expected = 2 * b * n * (forward + value_back + actor_back) / 1e9
    assert update_gflop(tr) == pytest.approx(expected, rel=1e-9)
