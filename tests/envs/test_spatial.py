"""Issue 12: the spatial step (`World.spatial`, `envs.spatial.knn`) against the all-pairs tables — the same neighbours
in the same order with the same distances, the same contact flags, gaps and nearest-target rule, on random, clustered
and degenerate layouts (ties, bodies outside the arena, inactive slots, every query falling back)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from smaddpg_trl.bench import clustered_points
from smaddpg_trl.envs import make_env, spatial
from smaddpg_trl.envs.world import BIG

OUT = ("real_collision", "collision_uav", "collision_obstacle", "pseudo_collision", "out_of_range", "neighbours")


def _layout(w, kind: str, gen: torch.Generator) -> None:
    """Move every body: ``random`` (uniform in the arena), ``clustered`` (tight balls, denser than the probed blocks
    hold), ``ties`` (UAVs and landmarks on a coarse lattice: many equal distances), ``outside`` (a third of the
    UAVs beyond the arena's faces)."""
    lo, span = (w.center - w.half).view(3, 1, 1), (2 * w.half).view(3, 1, 1)
    p = lo + span * torch.rand(w.p.shape, generator=gen)
    if kind == "clustered":
        p = clustered_points(w, gen)
    elif kind == "ties":
        p = lo + 20.0 * torch.randint(0, 4, w.p.shape, generator=gen).float()
    elif kind == "outside":
        p[:, : w.U // 3] += span * (1.0 + torch.rand(3, w.U // 3, w.B, generator=gen))
    w.p = p.contiguous()
    w.v = torch.randn(w.v.shape, generator=gen)


def outputs(w) -> dict:
    """Every geometry output of the world's last `geometry` (the flags, gaps, features, nearest target, closest UAV and
    contact force) — what two ways of stepping one state are compared on."""
    o = {k: getattr(w, k).clone() for k in OUT}
    o["min_gap"] = w.min_gap.clamp(max=0.5 * BIG)
    o["nearest_landmark"] = w.nearest_landmark()
    o["closest_uav"] = w.closest_uav(slice(0, w.U), w.landmarks).clamp(max=BIG)
    o["force"] = w.contact_force()
    return o


def _both(w):
    """Every geometry output of the all-pairs step and of the spatial step, from one state."""
    out = {}
    for mode in (False, True):
        w.spatial = mode
        w.geometry()
        out[mode] = outputs(w)
    return out[False], out[True]


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["random", "clustered", "ties", "outside"]),
       scenario=st.sampled_from(["planning", "deception", "communication"]), n=st.integers(20, 70),
       inactive=st.booleans(),
       probe=st.sampled_from([1, 4]), chunk=st.sampled_from([spatial.CHUNK, 3000]), obstacles=st.sampled_from([0, 4]))
def test_the_spatial_step_gives_the_all_pairs_geometry(seed, kind, scenario, n, inactive, probe, chunk, obstacles):
    env = make_env(scenario, num_envs=6, n_agents=n if not inactive else n // 2, max_agents=n, seed=seed,
                   n_obstacles=obstacles, contact_features=seed % 2 == 0)
    env.reset()
    w = env.world
    w.probe = probe  # 1: most queries fall back to every body, which must be exact too
    _layout(w, kind, torch.Generator().manual_seed(seed))
    old, spatial.CHUNK = spatial.CHUNK, chunk  # 3000: the queries (and fallbacks) in chunks of a few rows
    try:
        ref, got = _both(w)
    finally:
        spatial.CHUNK = old
    act_u = w.act[: w.U] > 0.5
    for k in OUT + ("min_gap", "closest_uav"):
        assert torch.equal(got[k], ref[k]), k
    # the nearest target: every active UAV (an inactive one has no nearest landmark in either step)
    assert torch.equal(got["nearest_landmark"][act_u], ref["nearest_landmark"][act_u])
    # the force from the 8 nearest UAVs and every obstacle: the all-pairs sum to float rounding
    torch.testing.assert_close(got["force"], ref["force"], rtol=1e-5, atol=1e-6)


def test_knn_by_hand_ties_by_index_and_missing_neighbours():
    """Four bodies on a line, the query at the origin: bodies 1 and 3 tie at 1 m (index order), body 2 is invisible;
    asking for 4 returns the two visible ones, then distances >= BIG."""
    p = torch.tensor([[[5.0], [1.0], [0.5], [-1.0]], [[0.0]] * 4, [[0.0]] * 4]).view(3, 4, 1)
    vis = torch.tensor([[True], [True], [False], [True]])
    q = torch.zeros(3, 1, 1)
    box = dict(lo=torch.full((3, 1, 1), -10.0), span=torch.full((3, 1, 1), 20.0))
    idx, d = spatial.knn(q, p, vis, torch.ones(1, 1, dtype=torch.bool), 4, block=2, probe=1, **box)
    assert idx[0, :3, 0].tolist() == [1, 3, 0]
    assert d[0, :3, 0].tolist() == [1.0, 1.0, 5.0]
    assert d[0, 3, 0] >= BIG


def test_neighbour_search_blocks_takes_the_spatial_step_and_refuses_all_pairs_reads():
    assert not make_env("deception", num_envs=4, n_agents=6, max_agents=6, seed=0).world.spatial
    env = make_env("planning", num_envs=4, n_agents=40, max_agents=40, seed=0, neighbour_search="blocks")
    env.reset()
    assert env.world.spatial and env.world.dist is None
    td = env.rand_step(env.reset())
    assert td["next", "agents", "observation"].isfinite().all()
    with pytest.raises(RuntimeError, match="keeps no all-pairs tables"):
        env.world.dist_to(slice(0, 1), env.world.landmarks)
    with pytest.raises(ValueError, match="neighbour_search must be 'all_pairs' or 'blocks', got 'grid'"):
        make_env("planning", num_envs=4, n_agents=4, max_agents=4, seed=0, neighbour_search="grid")
