"""The ``spatial`` neighbour search (`envs.spatial.knn`) against the tables: the same neighbours in the same order with
the same distances, the same contact flags, gaps and nearest-target rule, on random, clustered and degenerate layouts
(ties, bodies outside the arena, inactive slots, every query falling back)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from smaddpg_trl.envs import make_env, spatial
from smaddpg_trl.envs.search import Search
from smaddpg_trl.envs.spatial import BIG

from .helpers import GEOMETRY, compare, layout

pytestmark = pytest.mark.speed


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["random", "clustered", "ties", "outside"]),
       scenario=st.sampled_from(["planning", "deception", "communication"]), n=st.integers(20, 70),
       inactive=st.booleans(),
       probe=st.sampled_from([1, 4]), chunk=st.sampled_from([spatial.CHUNK, 3000]), obstacles=st.sampled_from([0, 4]))
def test_the_spatial_step_gives_the_tables_geometry(seed, kind, scenario, n, inactive, probe, chunk, obstacles):
    env = make_env(scenario, num_envs=6, n_agents=n if not inactive else n // 2, max_agents=n, seed=seed,
                   n_obstacles=obstacles, contact_features=seed % 2 == 0)
    env.reset()
    w = env.world
    layout(w, kind, torch.Generator().manual_seed(seed))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(spatial, "CHUNK", chunk)  # 3000: the queries (and fallbacks) in chunks of a few rows
        # probe 1: most queries fall back to every body, which must be exact too
        ref, got = compare(w, Search("tables"), Search("spatial", probe=probe))
    act_u = w.act[: w.U] > 0.5
    for k in GEOMETRY + ("min_gap", "closest_uav"):
        assert torch.equal(got[k], ref[k]), k
    # the nearest target: every active UAV (an inactive one has no nearest landmark in either step)
    assert torch.equal(got["nearest_landmark"][act_u], ref["nearest_landmark"][act_u])
    # the force from the nearest UAVs and every obstacle: the all-pairs sum to float rounding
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


def test_neighbour_search_spatial_keeps_no_tables():
    env = make_env("planning", num_envs=4, n_agents=40, max_agents=40, seed=0, neighbour_search="spatial")
    env.reset()
    assert env.world.search.name == "spatial" and env.world.dist is None and env.world.rel is None
    td = env.rand_step(env.reset())
    assert td["next", "agents", "observation"].isfinite().all()
