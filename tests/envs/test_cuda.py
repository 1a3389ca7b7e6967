"""The world on CUDA (skipped where there is no GPU)."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from smaddpg_trl.envs import SCENARIOS, make_env

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_specs_and_rollout_on_cuda(scenario):
    env = make_env(scenario, num_envs=16, n_agents=4, max_agents=6, device="cuda")
    check_env_specs(env)
    ro = env.rollout(45, break_when_any_done=False)
    assert ro["next", "agents", "position"].is_cuda and ro["next", "agents", "reward"].isfinite().all()
