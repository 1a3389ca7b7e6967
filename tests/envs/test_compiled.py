"""The compiled step computes the same world as the eager one."""

from __future__ import annotations

import contextlib

import pytest
import torch

from smaddpg_trl.envs import make_env

pytestmark = pytest.mark.speed


def _eager_and_compiled(scenario: str, **kw):
    """The same env built eagerly and compiled, and their first observations."""
    eager, comp = make_env(scenario, **kw), make_env(scenario, compile=True, **kw)
    return eager, comp, eager.reset(), comp.reset()


def test_compiled_step_matches_eager():
    eager, comp, te, tc = _eager_and_compiled("deception", num_envs=16, n_agents=4, max_agents=5, seed=4)
    g = torch.Generator().manual_seed(0)
    for t in range(12):
        act = eager.full_action_spec.rand()
        act["agents", "action"] = torch.rand(16, 5, 3, generator=g) * 2 - 1
        act["adversary", "action"] = torch.rand(16, 1, 3, generator=g) * 2 - 1
        if t % 3 == 2:  # steps without a personality action use the second compiled graph
            del act["agents", "target"]
        elif t >= 8:  # after warm-up (guards skipped): other dtypes and layouts are normalised first
            act["agents", "target"] = act["agents", "target"].int()
            a = act["agents", "action"]
            act["agents", "action"] = a.transpose(1, 2).contiguous().transpose(1, 2)  # same values, other strides
            assert not act["agents", "action"].is_contiguous()
        if t == 11:  # a policy's action that still carries its graph: the env takes no gradient
            act["agents", "action"] = act["agents", "action"].clone().requires_grad_()
        te = eager.step(act.clone())["next"]
        # after warm-up, under no_grad as a TorchRL Collector steps (Dynamo guards the grad mode: a graph warmed in
        # another mode must not raise "Recompilation triggered with skip_guard_eval_unsafe stance")
        with torch.no_grad() if t in (9, 10) else contextlib.nullcontext():
            tc = comp.step(act.clone())["next"]
        assert not tc["agents", "observation"].requires_grad
        for key in [("agents", "position"), ("agents", "observation"), ("agents", "reward"),
                    ("adversary", "reward"), ("obstacles", "position")]:
            torch.testing.assert_close(tc[key], te[key], rtol=1e-4, atol=1e-4)
        assert torch.equal(tc["agents", "assigned"], te["agents", "assigned"])
    # the compiled step leaves no pair tables behind (`World.drop_pair_tables`: buffers its kernel would write out)
    assert comp.world.dist is None and eager.world.dist is not None


def test_a_global_state_the_graphs_were_not_warmed_in_compiles_one_instead_of_raising(monkeypatch):
    """After warm-up the compiled step skips Dynamo's guards; when no graph fits the caller's global state (another
    thread count, autocast, ...) Dynamo raises instead of compiling. The step then takes the guarded call (which
    compiles), warms again, and gives the eager numbers. (A stand-in for the compiled function: it raises as Dynamo
    does on its first unsafe call.)"""
    kw = dict(num_envs=4, n_agents=2, max_agents=3, seed=1)
    eager, env = make_env("planning", **kw), make_env("planning", **kw)
    calls = []

    def step_fn(actions, targets, screen):
        unsafe = torch._dynamo.eval_frame._stance.skip_guard_eval_unsafe
        calls.append(unsafe)
        if unsafe and calls.count(True) == 1:
            raise RuntimeError("Recompilation triggered with skip_guard_eval_unsafe stance. ...")
        return env._core_step(actions, targets, screen)

    env._compiled, env._step_fn = True, step_fn
    te, tc = eager.reset(), env.reset()
    for _ in range(5):
        act = eager.full_action_spec.rand()
        te, tc = eager.step(act.clone())["next"], env.step(act.clone())["next"]
        torch.testing.assert_close(tc["agents", "observation"], te["agents", "observation"])
    # guarded, guarded, unsafe (raised) -> guarded again, guarded, unsafe
    assert calls == [False, False, True, False, False, True]


def test_invalid_actions_to_a_compiled_step_raise_and_leave_the_world_as_it_was():
    """The compiled step checks its inputs inside its graph (`envs.inputs.screen`): a NaN action or a target outside the
    landmarks, before and after warm-up, raises the eager check's error naming the group, and undoes the step —
    positions, step counters, assignments and the next step's numbers are the eager env's."""
    eager, comp, te, tc = _eager_and_compiled("deception", num_envs=4, n_agents=3, max_agents=3, seed=5)
    g = torch.Generator().manual_seed(1)
    for t in range(6):
        act = eager.full_action_spec.rand()
        act["agents", "action"] = torch.rand(4, 3, 3, generator=g) * 2 - 1
        if t in (1, 4):  # while warming up and after (guards skipped)
            before = (comp.world.p.clone(), comp.world.steps.clone(), comp._assigned.clone())
            bad = act.clone()
            bad["agents", "action"][2, 1, 0] = float("nan")
            with pytest.raises(ValueError, match=r"\('agents', 'action'\) holds NaN or Inf"):
                comp.step(bad)
            bad = act.clone()
            bad["adversary", "target"][0, 0] = 7
            with pytest.raises(ValueError, match=r"\('adversary', 'target'\) must be in \[0, 2\]"):
                comp.step(bad)
            assert torch.equal(comp.world.p, before[0]) and torch.equal(comp.world.steps, before[1])
            assert torch.equal(comp._assigned, before[2])
        te, tc = eager.step(act.clone())["next"], comp.step(act.clone())["next"]
        for key in [("agents", "position"), ("agents", "observation"), ("adversary", "reward")]:
            torch.testing.assert_close(tc[key], te[key], rtol=1e-4, atol=1e-4)
        assert "_invalid" not in tc.keys()


def test_a_failed_compile_steps_eagerly_with_one_warning():
    """`compile=True` where Inductor cannot compile (no C++ compiler, say): one warning, then the eager step — the
    same world as an env built eagerly."""
    import warnings

    eager, comp, te, tc = _eager_and_compiled("planning", num_envs=4, n_agents=3, max_agents=3, seed=2)

    def broken(*_):
        raise RuntimeError("InductorError: no working C++ compiler found")

    comp._step_fn = broken
    act = eager.full_action_spec.rand()
    with pytest.warns(UserWarning, match="torch.compile of the env step failed.*compile_env=false"):
        tc = comp.step(tc.update(act.clone()))["next"]
    te = eager.step(te.update(act.clone()))["next"]
    assert not comp._compiled and not comp.world.search.fused
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # warned once: later steps are plain eager ones
        for _ in range(3):
            tc = comp.step(tc.update(act.clone()))["next"]
            te = eager.step(te.update(act.clone()))["next"]
    for key in [("agents", "position"), ("agents", "observation"), ("agents", "reward")]:
        assert torch.equal(tc[key], te[key])


def test_a_compiled_streamed_world_steps_the_eager_one_in_one_graph(monkeypatch):
    """``streamed``, compiled: `streamed`'s selections and the contact force are ops Dynamo calls as one node each (no
    graph break), and it steps the eager streamed step's world — on a spread layout and on a crowded one (every pair's
    force, `selected.CROWDED`); and the eager tables step's world (the selected UAVs' contact force: float rounding
    and the terms past `selected.CONTACT_REACH`)."""
    from torch._dynamo.utils import counters

    from smaddpg_trl.envs import streamed

    from .helpers import layout

    calls, contact = [], streamed.contact
    monkeypatch.setattr(streamed, "contact", lambda *a: calls.append(1) or contact(*a))
    kw = dict(num_envs=16, n_agents=12, max_agents=12, seed=3)
    tables, eager, comp = (make_env("deception", **kw), make_env("deception", neighbour_search="streamed", **kw),
                           make_env("deception", compile=True, neighbour_search="streamed", **kw))
    assert comp.world.search.fused and not eager.world.search.fused and tables.world.search.name == "tables"
    tt, te, tc = tables.reset(), eager.reset(), comp.reset()
    counters.clear()
    torch.manual_seed(3)
    for t in range(8):
        if t >= 4:  # three tight clusters per env (again each step, before the contacts spread them): a crowded world
            for env in (eager, comp):
                layout(env.world, "clustered", torch.Generator().manual_seed(t))
                env.world.geometry()
        calls.clear()
        act = eager.full_action_spec.rand()
        te = eager.step(te.update(act.clone()))["next"]
        tc = comp.step(tc.update(act.clone()))["next"]
        assert comp._compiled and bool(calls) == (t >= 4), t  # the crowded world's all-pairs force, both steps
        keys = [("agents", "position"), ("agents", "velocity"), ("agents", "observation"), ("agents", "reward"),
                ("adversary", "observation"), ("adversary", "uav_set")]
        for key in keys:
            torch.testing.assert_close(tc[key], te[key], rtol=1e-4, atol=1e-4)
        if t < 4:
            tt = tables.step(tt.update(act.clone()))["next"]
            for key in keys:
                torch.testing.assert_close(tc[key], tt[key], rtol=1e-4, atol=1e-4)
    assert not counters["graph_break"], dict(counters["graph_break"])
