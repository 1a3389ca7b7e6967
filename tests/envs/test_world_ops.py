"""The world's faster forms of library ops give the library's results (the same observations and rewards), and the
neighbour search it resolves when built."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from smaddpg_trl.envs import make_env, tables
from smaddpg_trl.envs.search import RANK_MAX, TABLES_MAX, Search, resolve

from .helpers import use


def test_the_neighbour_search_is_resolved_once_from_the_worlds_size():
    """``auto``: tables up to `TABLES_MAX` pair entries U·E·B, streamed past them; a compiled step also streams past
    U³·B = `RANK_MAX`; an explicit choice is kept; ``chunked``, ``spatial`` and ``blocks`` are aliases of streamed;
    anything else is refused with the list of choices."""
    assert make_env("deception", num_envs=64, n_agents=6, max_agents=6).world.search == Search("tables")
    assert resolve("auto", 49, 101, 1024).name == "streamed"  # deception, N = 48, B = 1024
    assert resolve("auto", 7, 17, 1024).name == "tables"  # N = 6
    assert TABLES_MAX // (7 * 17) > 1024 * 8  # (8x that batch still keeps tables)
    assert resolve("auto", 17, 40, 1024, compiled=False).name == "tables"  # 17 * 40 * 1024 = 0.7M entries
    assert resolve("auto", 17, 40, 1024, compiled=True) == Search("streamed", fused=True)  # 17³ · 1024 = 5.0M
    assert resolve("auto", 15, 40, 1024, compiled=True).name == "tables" and 15**3 * 1024 <= RANK_MAX
    assert resolve("tables", 300, 600, 1024).name == "tables" and resolve("streamed", 7, 17, 64).name == "streamed"
    for alias in ("chunked", "spatial"):
        assert resolve(alias, 7, 17, 64) == Search("streamed")
        assert resolve(alias, 7, 17, 64, compiled=True) == Search("streamed", fused=True)
    with pytest.raises(ValueError, match=r"must be one of \['auto', 'tables', 'chunked', 'streamed', 'spatial'\]"):
        resolve("grid", 7, 17, 64)
    for alias in ("chunked", "spatial", "blocks"):
        env = make_env("planning", num_envs=2, n_agents=3, max_agents=3, neighbour_search=alias)
        assert env.world.search == Search("streamed") and env.world.dist is None
    env = make_env("planning", num_envs=2, n_agents=3, max_agents=3, neighbour_search="streamed")
    assert env.world.search.name == "streamed" and env.world.dist is None and env.world.rel is None


@pytest.mark.speed
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), tie=st.booleans())
def test_nearest_landmark_is_argmin_with_its_tie_order(seed, n, tie):
    env = make_env("planning", num_envs=16, n_agents=n, max_agents=6, seed=seed)
    env.reset()
    w = env.world
    if tie:  # two landmarks at one place: the first one wins, as with argmin
        p = w.p.clone()
        p[:, w.landmarks.start + 1] = p[:, w.landmarks.start]
        w.p = p
        w.geometry()
    torch.testing.assert_close(w.nearest_landmark(), w.dist[:, w.landmarks].argmin(1), rtol=0, atol=0)


@pytest.mark.speed
def test_the_contact_force_without_the_last_steps_tables_is_the_same_bit_for_bit():
    """A compiled step keeps no pair tables (`World.drop_pair_tables`); the next step's contact force builds the entries
    it reads from the positions again: the same force, bit for bit, on a world where bodies touch."""
    env = make_env("deception", num_envs=32, n_agents=5, max_agents=6, seed=1)
    env.reset()
    w = env.world
    p = w.p.clone()
    p[:, 1] = p[:, 0] + torch.tensor([1.0, 0.5, 0.0]).view(3, 1)  # UAVs 0 and 1 about a metre apart
    p[:, w.obstacles.start] = p[:, 2] + 2.0  # an obstacle beside UAV 2
    w.p = p
    w.geometry()
    ref = w.contact_force()
    assert ref[:, :3].abs().amax() > 1.0  # (in contact: not the ~0 force of far bodies)
    w.drop_pair_tables()
    assert w.rel is None and w.dist is None and w.gap is None and w.neighbour_parts is None
    assert torch.equal(w.contact_force(), ref)


def _nearest_from_all_pairs(w, block, k, with_vel):
    """The reference `World.nearest`: every pair's features from the all-pairs tables, sorted by (distance, index)."""
    cfg, U = w.cfg, w.U
    d = w.dist[:, block]
    parts = [w.rel[:, :, block] / cfg.distance_scale]
    if with_vel:
        vel = w.v[:, block].unsqueeze(1) - w.v[:, :U].unsqueeze(2)
        parts.append(vel / cfg.v_max)
    x = torch.cat(parts, 0)
    order = torch.sort(d, dim=1, stable=True).indices[:, :k]  # ties by index
    x = torch.gather(x, 2, order.unsqueeze(0).expand(x.shape[0], -1, -1, -1))
    present = (torch.gather(d, 1, order) < 1e8).float()
    feat = torch.cat([x, torch.ones_like(present).unsqueeze(0)], 0) * present
    if feat.shape[2] < k:
        feat = torch.cat([feat, feat.new_zeros(feat.shape[0], U, k - feat.shape[2], w.B)], 2)
    return feat.permute(1, 2, 0, 3).reshape(U, -1, w.B).transpose(0, 1)


@pytest.mark.speed
@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 12), scenario=st.sampled_from(["planning", "deception"]),
       tie=st.booleans(), n_obstacles=st.sampled_from([0, 1, 4]), big=st.booleans())
def test_nearest_is_the_all_pairs_selection_exactly(seed, n, scenario, tie, n_obstacles, big):
    """`World.nearest` builds the k selected bodies' features only: bit for bit what sorting every pair's gives,
    with inactive slots, ties (two bodies at one place), blocks smaller than k and no obstacles at all; blocks of
    at most 2k bodies (every pair's features, one gather) and of more (``big``: the k selected bodies' only)."""
    M = 12 if big else 6
    env = make_env(scenario, num_envs=8, n_agents=min(n, M), max_agents=M, seed=seed,
                   n_obstacles=n_obstacles, max_obstacles=12 if big and n_obstacles else None)
    td = env.reset()
    for _ in range(3):
        td = env.step(env.full_action_spec.rand().update(td.exclude(*env.full_action_spec.keys(True, True))))
        td = td.get("next").exclude("reward", "done", "terminated", "truncated")
    w = env.world
    if tie:
        p = w.p.clone()
        p[:, w.landmarks.start + 1] = p[:, w.landmarks.start]
        p[:, 1] = p[:, 0] if w.U > 2 else p[:, 1]
        w.p = p
        w.geometry()
    for block, k, vel in ((w.uav, w.cfg.k_agents, True), (w.obstacles, w.cfg.k_obstacles, True),
                          (w.landmarks, w.cfg.k_landmarks, False), (w.landmarks, 1, False)):
        torch.testing.assert_close(w.nearest(block, k, vel), _nearest_from_all_pairs(w, block, k, vel), rtol=0,
                                   atol=0)


def _rollout(scenario: str, n: int, steps: int, search: Search | None, **world) -> list:
    """Every output of `steps` steps under fixed random actions, with the neighbour search ``search`` (None: the
    default, tables)."""
    env = make_env(scenario, num_envs=5, n_agents=n, max_agents=n + 2, seed=3, **world)
    if search is not None:
        use(env.world, search)
    gen = torch.Generator().manual_seed(0)
    td, outs = env.reset(), []
    for _ in range(steps):
        act = env.full_action_spec.zero()
        for key in act.keys(True, True):
            if key[-1] == "action":
                act.set(key, torch.rand(act.get(key).shape, generator=gen) * 2 - 1)
        td = env.step(td.update(act))
        outs.append(td.get("next").clone())
        td = td.get("next").exclude("reward", "done", "terminated", "truncated")
    assert (env.world.rel is None) == (search is not None)  # the streamed path was the one taken
    return outs


@pytest.mark.speed
def test_pick_by_one_hot_weights_compiled_is_the_gather_bit_for_bit():
    """`tables.pick` by one-hot weights (a compiled step's, over a block of at most `RANK_PAD` bodies), compiled,
    gives the gather's numbers exactly (a -0 comes out +0: equal as numbers), the block's last body included."""
    g = torch.Generator().manual_seed(0)
    x = torch.randn(3, 6, 32, generator=g)
    x[1, 2, :4] = -0.0
    idx = torch.randint(0, 6, (5, 32), generator=g)
    idx[0] = 5
    compiled = torch.compile(tables.pick, dynamic=False)
    got, ref = compiled(x, idx, True), tables.pick(x, idx)
    assert torch.equal(got, ref) and torch.equal(got.view(torch.int32)[ref.ne(0)],
                                                 ref.view(torch.int32)[ref.ne(0)])  # every non-zero bit for bit
    assert torch.equal(ref, torch.stack([x[:, idx[i], torch.arange(32)] for i in range(5)], 1))


@pytest.mark.speed
@pytest.mark.parametrize("scenario,n,m", [("planning", 4, 4), ("planning", 3, 4), ("deception", 4, 4),
                                          ("deception", 5, 6)])
def test_the_compiled_steps_pairs_once_contact_force_is_the_rows_force(scenario, n, m):
    """`tables.pairs_once` (the compiled tables step's form: each UAV pair's term once, the partner's the
    exact negation) against the rows' sum on a world where UAVs touch, U even and odd, an inactive slot included: the
    same force up to the summation order."""
    env = make_env(scenario, num_envs=16, n_agents=n, max_agents=m, seed=3)
    env.reset()
    w = env.world
    g = torch.Generator().manual_seed(0)
    p = w.p.clone()
    p[:, : w.U] = p[:, :1] + torch.randn(3, w.U, 16, generator=g) * 1.5  # every UAV within a few metres of UAV 0
    p[:, w.obstacles.start] = p[:, 1] + 2.0
    w.p = p
    w.geometry()
    ref = w.contact_force()
    assert ref.abs().amax() > 1.0  # (in contact)
    got = tables.pairs_once(w)
    torch.testing.assert_close(got, ref, rtol=1e-5, atol=1e-4)
    assert torch.equal(got[:, w.act[: w.U] < 0.5], ref[:, w.act[: w.U] < 0.5])  # inactive slots feel nothing
