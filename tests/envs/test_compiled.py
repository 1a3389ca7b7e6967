"""The compiled step computes the same world as the eager one."""

from __future__ import annotations

import torch

from smaddpg_trl.envs import make_env


def test_compiled_step_matches_eager():
    kw = dict(num_envs=16, n_agents=4, max_agents=5, seed=4)
    eager, comp = make_env("deception", **kw), make_env("deception", compile=True, **kw)
    te, tc = eager.reset(), comp.reset()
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
        te = eager.step(act.clone())["next"]
        tc = comp.step(act.clone())["next"]
        for key in [("agents", "position"), ("agents", "observation"), ("agents", "reward"),
                    ("adversary", "reward"), ("obstacles", "position")]:
            torch.testing.assert_close(tc[key], te[key], rtol=1e-4, atol=1e-4)
        assert torch.equal(tc["agents", "assigned"], te["agents", "assigned"])


def test_a_failed_compile_steps_eagerly_with_one_warning():
    """`compile=True` where Inductor cannot compile (no C++ compiler, say): one warning, then the eager step — the
    same world as an env built eagerly."""
    import warnings

    import pytest

    kw = dict(num_envs=4, n_agents=3, max_agents=3, seed=2)
    eager, comp = make_env("planning", **kw), make_env("planning", compile=True, **kw)

    def broken(*_):
        raise RuntimeError("InductorError: no working C++ compiler found")

    comp._step_fn = broken
    te, tc = eager.reset(), comp.reset()
    act = eager.full_action_spec.rand()
    with pytest.warns(UserWarning, match="torch.compile of the env step failed.*compile_env=false"):
        tc = comp.step(tc.update(act.clone()))["next"]
    te = eager.step(te.update(act.clone()))["next"]
    assert not comp._compiled
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # warned once: later steps are plain eager ones
        for _ in range(3):
            tc = comp.step(tc.update(act.clone()))["next"]
            te = eager.step(te.update(act.clone()))["next"]
    for key in [("agents", "position"), ("agents", "observation"), ("agents", "reward")]:
        assert torch.equal(tc[key], te[key])
