"""The committed policies (`experiments/policies/`, `checkpoint export`) re-derive their table's numbers without
training: loaded safely, evaluated as a run."""

from __future__ import annotations

from pathlib import Path

import pytest

from smaddpg_trl.evaluate import evaluate

POLICIES = Path(__file__).resolve().parents[1] / "experiments" / "policies"
HEADLINE = POLICIES / "table3" / "n6_smaddpg_vs_ddpg" / "seed0"


@pytest.mark.skipif(not HEADLINE.exists(), reason="no committed headline policy in this checkout")
def test_the_committed_table3_policy_covers_the_goal_and_keeps_the_adversary_at_chance():
    out = evaluate(HEADLINE, episodes=64, num_envs=64, seed=4242)
    assert out["scenario"] == "deception" and out["algo"] == "smaddpg" and out["n_agents"] == 6
    # its record (eval_heldout.json, 1000 episodes): AG 99.5 %, ADV 0.3 %, assignment 1.11 of the Hungarian optimum
    assert out["success"] >= 0.95 and out["adv_success"] <= 1 / 6
    assert 1.0 <= out["assign_ratio"] <= 1.3
