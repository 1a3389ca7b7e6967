"""Eqs. 8–9 against a worked example and against the literal sequential loop of Alg. 1."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.modules.central_sync import CentralSync


def literal(local, central, tau, active):
    """Alg. 1 lines 22–25, one agent after the other."""
    local, central = local.clone(), central.clone()
    for i in range(local.shape[0]):
        if active[i]:
            central = tau * local[i] + (1 - tau) * central
            local[i] = tau * central + (1 - tau) * local[i]
    return local, central


def test_worked_example():
    # τ = 0.5, θ_N = 0, θ_0 = 1, θ_1 = 2:
    #   i=0: θ_N = .5·1 + .5·0 = 0.5;   θ_0 = .5·0.5 + .5·1 = 0.75
    #   i=1: θ_N = .5·2 + .5·.5 = 1.25; θ_1 = .5·1.25 + .5·2 = 1.625
    local = TensorDict({"w": torch.tensor([[1.0], [2.0]])}, batch_size=[2])
    sync = CentralSync(local, tau=0.5, central=TensorDict({"w": torch.tensor([0.0])}, batch_size=[]))
    sync()
    assert local["w"].squeeze(-1).tolist() == pytest.approx([0.75, 1.625])
    assert sync.central["w"].item() == pytest.approx(1.25)


@pytest.mark.parametrize("tau", [0.01, 0.3, 1.0])
def test_matches_sequential_loop_with_inactive_slots(tau):
    g = torch.Generator().manual_seed(0)
    w = torch.randn(12, 5, 4, generator=g)
    b = torch.randn(12, 4, generator=g)
    local = TensorDict({"layer": {"w": w.clone(), "b": b.clone()}}, batch_size=[12])
    central = TensorDict({"layer": {"w": torch.randn(5, 4, generator=g), "b": torch.zeros(4)}}, batch_size=[])
    active = torch.tensor([1, 1, 0, 1, 0, 0, 1, 1, 1, 0, 1, 0], dtype=torch.bool)
    ref_w, ref_cw = literal(w, central["layer", "w"], tau, active)
    ref_b, ref_cb = literal(b, central["layer", "b"], tau, active)
    sync = CentralSync(local, tau=tau, central=central)
    for _ in range(1):
        sync(active)
    torch.testing.assert_close(local["layer", "w"], ref_w, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(local["layer", "b"], ref_b, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(sync.central["layer", "w"], ref_cw, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(sync.central["layer", "b"], ref_cb, rtol=1e-5, atol=1e-6)
    assert torch.equal(local["layer", "w"][~active], w[~active])  # inactive slots untouched


def test_repeated_sync_converges_to_consensus_and_spawn_copies_centre():
    local = TensorDict({"w": torch.arange(6.0).view(6, 1)}, batch_size=[6])
    sync = CentralSync(local, tau=0.2)
    for _ in range(300):
        sync()
    assert local["w"].std().item() < 1e-4
    local["w"][3] = 100.0
    sync.spawn(torch.tensor([False, False, False, True, False, False]))
    assert local["w"][3].item() == pytest.approx(sync.central["w"].item())


def test_tau_out_of_range():
    with pytest.raises(ValueError, match=r"tau must be in \(0, 1\]"):
        CentralSync(TensorDict({"w": torch.zeros(2, 1)}, batch_size=[2]), tau=0.0)


def test_no_active_agent_changes_nothing():
    w = torch.randn(4, 3)
    local = TensorDict({"w": w.clone()}, batch_size=[4])
    sync = CentralSync(local, tau=0.3)
    centre = sync.central["w"].clone()
    sync(torch.zeros(4, dtype=torch.bool))
    assert torch.equal(local["w"], w) and torch.equal(sync.central["w"], centre)
