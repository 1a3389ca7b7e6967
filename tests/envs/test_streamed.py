"""The ``streamed`` neighbour search (`envs.streamed`) against the tables: the same neighbours in the same order, the
same contact flags, gaps, nearest targets and closest distances, and the contact force to float rounding, on random,
clustered and degenerate layouts; and whole rollouts bit for bit.

The kernels' logic is checked eagerly (``Search.compile_kernels=False``: the same functions, the tables' own eager
`sqrt`, so equality is exact); the compiled tests allow the correctly rounded `sqrt`'s 1 ulp."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from smaddpg_trl.envs import make_env, selected, streamed, world
from smaddpg_trl.envs.search import Search
from smaddpg_trl.envs.tables import BIG

from .helpers import GEOMETRY, compare, layout, use

pytestmark = pytest.mark.speed

TABLES, EAGER, COMPILED = Search("tables"), Search("streamed", compile_kernels=False), Search("streamed")


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), kind=st.sampled_from(["random", "clustered", "ties", "outside"]),
       scenario=st.sampled_from(["planning", "deception", "communication"]), n=st.integers(3, 40),
       inactive=st.booleans(), chunk=st.sampled_from([streamed.CHUNK, 500]), obstacles=st.sampled_from([0, 4]))
def test_the_streamed_step_gives_the_tables_geometry(seed, kind, scenario, n, inactive, chunk, obstacles):
    env = make_env(scenario, num_envs=5, n_agents=n if not inactive else max(1, n // 2), max_agents=n,
                   seed=seed, n_obstacles=obstacles)
    env.reset()
    w = env.world
    layout(w, kind, torch.Generator().manual_seed(seed))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(streamed, "CHUNK", chunk)  # 500: kernels over one row, or a few, at a time
        mp.setattr(world, "CHUNK", chunk)  # and the obstacles' table selected a few UAV rows at a time
        ref, got = compare(w, TABLES, EAGER)
    act_u = w.act[: w.U] > 0.5
    for k in GEOMETRY + ("min_gap", "closest_uav"):
        assert torch.equal(got[k], ref[k]), k
    assert torch.equal(got["nearest_landmark"][act_u], ref["nearest_landmark"][act_u])
    torch.testing.assert_close(got["force"], ref["force"], rtol=1e-6, atol=1e-6)  # every pair, another sum order


def test_select_by_hand_ties_by_index_self_and_missing():
    """Five bodies on a line, the queries are bodies 0 and 2: ties by index, a body never its own neighbour, an
    invisible body last (>= BIG), k = every body."""
    x = torch.tensor([0.0, 1.0, -1.0, 1.0, 3.0])
    p = torch.stack([x, torch.zeros(5), torch.zeros(5)]).view(3, 5, 1)
    pa = torch.tensor([1.0, 1.0, 1.0, 1.0, 0.0]).view(5, 1)  # body 4 hidden
    me = torch.ones(2, 5, 1)
    me[0, 0] = me[1, 2] = 0.0
    idx, d = streamed.select(p[:, [0, 2]], torch.ones(2, 1), p, pa, me, 5, False)
    assert idx[0, :, 0].tolist()[:3] == [1, 2, 3]  # 1, 2, 3 all at 1 m: index order
    assert idx[1, :, 0].tolist()[:3] == [0, 1, 3]  # from -1: body 0 at 1 m, then 1 and 3 tie at 2 m
    assert d[0, :3, 0].tolist() == [1.0, 1.0, 1.0] and d[1, :3, 0].tolist() == [1.0, 2.0, 2.0]
    assert (d[:, 3:] >= BIG).all()  # itself and the hidden body


@pytest.mark.parametrize("scenario", ["planning", "deception", "communication"])
def test_a_streamed_rollout_is_the_tables_rollout(scenario):
    """25 steps with contact forces on, inactive slots: every output the tables give, bit for bit (the
    eager kernels: the same floats)."""
    from .test_world_ops import _rollout

    kw = dict(n_obstacles=3)
    ref, got = _rollout(scenario, 5, 25, None, **kw), _rollout(scenario, 5, 25, EAGER, **kw)
    for step, (a, b) in enumerate(zip(ref, got)):
        bad = [k for k in a.keys(True, True) if not (a[k] == b[k]).all()]
        assert not bad, f"step {step}: {bad}"


def test_streamed_kernels_compiled_match_the_tables():
    """The kernels as `torch.compile` runs them (the default): the same neighbours and flags as the tables; the
    distances, gaps and force to the rounding of the two `sqrt`s (compiled: IEEE's; eager: within 1 ulp of it)."""
    env = make_env("deception", num_envs=16, n_agents=12, max_agents=12, seed=1)
    env.reset()
    w = env.world
    layout(w, "random", torch.Generator().manual_seed(1))
    ref, got = compare(w, TABLES, COMPILED)
    assert not streamed._failed, streamed._failed  # it compiled
    for k in ("real_collision", "collision_uav", "collision_obstacle", "pseudo_collision", "out_of_range"):
        assert torch.equal(got[k], ref[k]), k
    torch.testing.assert_close(got["neighbours"], ref["neighbours"], rtol=1e-5, atol=1e-5)
    for k in ("min_gap", "closest_uav", "force"):
        torch.testing.assert_close(got[k], ref[k], rtol=1e-6, atol=1e-5)


def test_a_crowded_world_sums_every_pair(monkeypatch):
    """Three tight clusters per env crowd every UAV (`selected.CROWDED`): the force is then every pair's sum
    (`streamed.contact`), the tables' to float rounding; a spread world takes the selected UAVs instead."""
    calls = []
    contact = streamed.contact
    monkeypatch.setattr(streamed, "contact", lambda *a, **kw: calls.append(1) or contact(*a, **kw))
    env = make_env("planning", num_envs=4, n_agents=20, max_agents=20, seed=2)
    env.reset()
    w = env.world
    for kind, crowded in (("clustered", True), ("random", False)):
        layout(w, kind, torch.Generator().manual_seed(2))
        calls.clear()
        ref, got = compare(w, TABLES, EAGER)
        assert bool(calls) == crowded, kind
        torch.testing.assert_close(got["force"], ref["force"], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("compiled", [False, True])
def test_a_few_crowded_uavs_sum_every_uav_in_the_row_kernel(monkeypatch, compiled):
    """A spread world with one tight group of 4 UAVs in env 0 (under `selected.CROWDED` of the (UAV, env) pairs
    crowded): those UAVs' force sums every UAV of their env (`streamed.contact_rows`, compiled or not), the others'
    their selected UAVs — the tables' force to float rounding; the all-pairs tile kernel is not called."""
    calls = {"rows": [], "tiles": []}
    rows, tiles = streamed.contact_rows, streamed.contact
    monkeypatch.setattr(streamed, "contact_rows", lambda *a: calls["rows"].append(len(a[2])) or rows(*a))
    monkeypatch.setattr(streamed, "contact", lambda *a: calls["tiles"].append(1) or tiles(*a))
    env = make_env("planning", num_envs=4, n_agents=20, max_agents=20, seed=2)
    env.reset()
    w = env.world
    layout(w, "random", torch.Generator().manual_seed(2))
    w.p[:, 1:4, 0] = w.p[:, :1, 0] + 4.0 * torch.eye(3)  # UAVs 1-3 of env 0 4 m from UAV 0: overlapping spheres
    ref, got = compare(w, TABLES, COMPILED if compiled else EAGER)
    assert calls["rows"] and 4 <= calls["rows"][-1] < selected.CROWDED * 20 * 4 and not calls["tiles"], calls
    assert ref["force"][:, :4, 0].abs().amax() > 0.1  # (the group pushes itself apart)
    torch.testing.assert_close(got["force"], ref["force"], rtol=1e-6, atol=1e-6)


def test_contact_rows_and_tiles_against_a_float64_sum(monkeypatch):
    """Both kernels (compiled) against every pair summed in float64, with inactive UAVs, a far group (its tile pairs
    with the near one pruned) and calls of a few items (`CHUNK`, a call of one item padded)."""
    from smaddpg_trl.envs.kinematics import norm
    from smaddpg_trl.envs.tables import push

    g = torch.Generator().manual_seed(5)
    U, B = 37, 6
    p = torch.randn(3, U, B, generator=g) * 6.0
    p[:, 20:] += 150.0  # a second group far away: its pairs with the first are pruned
    pa = (torch.rand(U, B, generator=g) > 0.2).float()
    cd, scale, margin = 6.0, 0.5, 0.5
    ref = torch.zeros(3, U, B, dtype=torch.float64)
    for i in range(U):
        rel = p.double() - p[:, i : i + 1].double()  # [3, U, B]
        a = pa.double() * pa[i].double() * (torch.arange(U) != i).double().view(U, 1)
        d = norm(rel) + (1 - a) * BIG
        ref[:, i] = push(rel.unsqueeze(1), d.unsqueeze(0), (d - cd).unsqueeze(0), scale, margin)[:, 0]
    qi, bi = torch.meshgrid(torch.arange(U), torch.arange(B), indexing="ij")
    pick = torch.rand(U, B, generator=g) < 0.6
    qi, bi = qi[pick], bi[pick]
    for chunk in (streamed.CHUNK, 3 * U, 200):
        monkeypatch.setattr(streamed, "CHUNK", chunk)
        rows = streamed.contact_rows(p, pa, qi, bi, cd, scale, margin)  # [3, F]
        torch.testing.assert_close(rows.double(), ref[:, qi, bi], rtol=1e-5, atol=1e-5)
        for reach in (selected.CONTACT_REACH, 110.0):  # (past 104 margins a term is 0 in float32: nothing dropped)
            got = streamed.contact(p, pa, cd, scale, margin, reach).double()
            torch.testing.assert_close(got, ref, rtol=1e-5, atol=1e-5)
    assert not streamed._failed, streamed._failed


def test_batches_cover_every_item_once():
    """`_batches` covers every item once, in order, in calls of at most ``per`` items and at least two (a call of one
    item is padded: Dynamo would specialise the dynamic dimension at size 1)."""
    for n, per in ((1, 64), (2, 64), (5, 64), (64, 64), (65, 64), (129, 64), (1000, 7)):
        seen = []
        for i, m, (xi,) in streamed._batches(n, per, torch.arange(n), fill=-1):
            assert 2 <= len(xi) <= max(per, 2) and xi[:m].tolist() == list(range(i, i + m)) and (xi[m:] == -1).all()
            seen.append(m)
        assert sum(seen) == n


@pytest.mark.parametrize("obstacles", [0, 4])
def test_contact_terms_compiled_are_the_eager_terms_bit_for_bit(obstacles):
    """`selected.contact_terms` (the selected UAVs' and the obstacles' contact terms, one compiled kernel in the
    streamed step) gives the eager ops' floats exactly: the same subtractions, softplus, divisions and
    sums; and without the selected UAVs (a crowded world's tiles hold them) the obstacles' part alone."""
    env = make_env("deception", num_envs=16, n_agents=12, max_agents=12, seed=3, n_obstacles=obstacles)
    env.reset()
    w = env.world
    layout(w, "clustered", torch.Generator().manual_seed(3))
    use(w, COMPILED)
    U, O = w.U, w.O
    idx, d = w._sel["uav"]
    gap = d - w.contact_d[:, :1]
    d_o, gap_o = w._sel["obstacles"]
    p_o = w.p[:, U : U + O] if O else None
    scale, margin = w.cfg.contact_force * w.cfg.contact_margin, w.cfg.contact_margin
    assert (gap < 5 * margin).any()  # (the clustered layout: terms far from 0)
    for sel in ((idx, d, gap), (None, None, None)):
        eager = selected.contact_terms(w.p[:, :U], *sel, p_o, d_o, gap_o, scale, margin)
        with torch.no_grad():
            got = streamed.call("contact_terms", w.p[:, :U], *sel, p_o, d_o, gap_o, scale, margin)
        assert not streamed._failed, streamed._failed
        for a, b in zip(eager, got):
            assert (a is None) == (b is None) and (a is None or torch.equal(a, b))
    assert (eager[0] is None) == (O == 0)
