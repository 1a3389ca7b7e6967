#!/usr/bin/env bash
# The README's issue-9 tables: deception's four Table 3 pairings, communication (SMADDPG / MADDPG / DDPG,
# MADDPG at MPE's N=1), planning's assignment gap. Each run trains into outputs/exp9/<name>/seed<S> and
# writes eval.json (1000 greedy episodes, seed 12345) at its end; the cross-play rows are evaluate calls.
#   bash experiments/fair_baselines.sh [SEEDS="0"] [N=6]
# Two at a time on a 2-core machine: run two copies with different SEEDS, or prefix PAR=1 to background
# each training (trainer.threads=1).
set -euo pipefail
SEEDS=${1:-0}; N=${2:-6}; PY=${PY:-.venv/bin/python}
train() {  # train NAME overrides...
  local name=$1; shift
  local d=outputs/exp9/$name/seed$s
  [ -f "$d/eval.json" ] || $PY -m smaddpg_trl.train "$@" seed=$s trainer.threads=1 trainer.progress=false \
    hydra.run.dir=$d
}
for s in $SEEDS; do
  for a in smaddpg ddpg; do
    for b in ddpg smaddpg; do
      train deception_n${N}_${a}_vs_${b} scenario=deception scenario.n_agents=$N algo=$a adversary_algo=$b
    done
  done
  # SMADDPG's cooperators against the adversary that learned against DDPG cooperators (it learned to follow)
  $PY -m smaddpg_trl.evaluate run_dir=outputs/exp9/deception_n${N}_smaddpg_vs_ddpg/seed$s \
    adversary=outputs/exp9/deception_n${N}_ddpg_vs_ddpg/seed$s out=eval_vs_ddpg_adversary.json | tail -n 1
  # what an adversary could score against the DDPG cooperators: scripted rules reading its own observation, and a
  # behaviour clone of one into the adversary's own network (README, "The DDPG adversary is a learning failure")
  $PY experiments/adversary_probe.py outputs/exp9/deception_n${N}_ddpg_vs_ddpg/seed$s \
    --out outputs/exp9/deception_n${N}_ddpg_vs_ddpg/seed$s/adversary_probe.json
  [ "$N" = 6 ] && $PY experiments/adversary_probe.py outputs/exp9/deception_n${N}_ddpg_vs_ddpg/seed$s --clone closest
  # the adversary's set networks with an attention readout; the paper's 30000-episode budget
  train deception_n${N}_ddpg_vs_ddpg_attention scenario=deception scenario.n_agents=$N algo=ddpg adversary_algo=ddpg \
    adversary_algo.set_attention=true
  train deception_n${N}_ddpg_vs_ddpg_e30k scenario=deception scenario.n_agents=$N algo=ddpg adversary_algo=ddpg \
    trainer.episodes=30000
  train deception_n${N}_ddpg_vs_ddpg_sigma03 scenario=deception scenario.n_agents=$N algo=ddpg adversary_algo=ddpg \
    adversary_algo.sigma_end=0.3
  train deception_n${N}_ddpg_vs_ddpg_attention_sigma03 scenario=deception scenario.n_agents=$N algo=ddpg \
    adversary_algo=ddpg adversary_algo.sigma_end=0.3 adversary_algo.set_attention=true
  train planning_n${N}_smaddpg scenario=planning scenario.n_agents=$N algo=smaddpg
  # 2 eq.-10 steps a round instead of 8 (docs/training.md, the assignment bandit): the planning rows of session 6
  train planning_n${N}_smaddpg_gu2 scenario=planning scenario.n_agents=$N algo=smaddpg algo.global_updates=2
  train planning_n${N}_smaddpg_gu2_lr5e-4_e24k scenario=planning scenario.n_agents=$N algo=smaddpg \
    algo.global_updates=2 algo.global_lr=5e-4 trainer.episodes=24000
  train communication_n${N}_smaddpg scenario=communication scenario.n_agents=$N algo=smaddpg
  train communication_n${N}_maddpg scenario=communication scenario.n_agents=$N algo=maddpg
  train communication_n${N}_ddpg scenario=communication scenario.n_agents=$N algo=ddpg
  train communication_n1_maddpg scenario=communication scenario.n_agents=1 algo=maddpg
  train communication_n1_maddpg_e32k scenario=communication scenario.n_agents=1 algo=maddpg trainer.episodes=32000
  # session 8's tries at MADDPG N=1's precision (README)
  train communication_n1_maddpg_sigma015 scenario=communication scenario.n_agents=1 algo=maddpg algo.sigma_end=0.15
  train communication_n1_maddpg_rs1 scenario=communication scenario.n_agents=1 algo=maddpg algo.reward_scale=1.0
  train communication_n1_maddpg_arrival scenario=communication scenario.n_agents=1 algo=maddpg \
    +scenario.world.arrival_reward=true
  train communication_n1_maddpg_ups2 scenario=communication scenario.n_agents=1 algo=maddpg trainer.updates_per_step=2
  # session 9: today's MADDPG defaults (128 wide, averaged greedy policy) are the plain communication_n1_maddpg row;
  # the two parts alone, and the earlier 64-wide MADDPG
  train communication_n1_maddpg_h128_latest scenario=communication scenario.n_agents=1 algo=maddpg algo.policy_ema=null
  train communication_n1_maddpg_h64_ema scenario=communication scenario.n_agents=1 algo=maddpg algo.hidden=64
  train communication_n1_maddpg_h64 scenario=communication scenario.n_agents=1 algo=maddpg algo.hidden=64 \
    algo.policy_ema=null
  # one speaker slot per listener (the per-channel credit), at the earlier width and with today's defaults
  train communication_n${N}_maddpg_per_listener_h64 scenario=communication scenario.n_agents=$N algo=maddpg \
    +scenario.world.speaker_per_listener=true algo.hidden=64 algo.policy_ema=null
  train communication_n${N}_maddpg_per_listener scenario=communication scenario.n_agents=$N algo=maddpg \
    +scenario.world.speaker_per_listener=true
  train communication_n${N}_ddpg_per_listener scenario=communication scenario.n_agents=$N algo=ddpg \
    +scenario.world.speaker_per_listener=true
  # both DDPG sides acting with averaged actors; and 128 wide as well
  train deception_n${N}_ddpg_vs_ddpg_ema scenario=deception scenario.n_agents=$N algo=ddpg adversary_algo=ddpg \
    algo.policy_ema=0.001 adversary_algo.policy_ema=0.001
  train deception_n${N}_ddpg_vs_ddpg_h128_ema scenario=deception scenario.n_agents=$N algo=ddpg adversary_algo=ddpg \
    algo.hidden=128 adversary_algo.hidden=128 algo.policy_ema=0.001 adversary_algo.policy_ema=0.001
  # session 10: MADDPG's agent-centric joint critic (now its default) with the per-listener speaker is the plain
  # communication_n${N}_maddpg_per_listener row; eq. 18's arrival term in deception's task reward (the paper's eq. 20)
  train deception_n${N}_ddpg_vs_ddpg_arrival scenario=deception scenario.n_agents=$N algo=ddpg adversary_algo=ddpg \
    +scenario.world.arrival_reward=true
  train deception_n${N}_smaddpg_vs_ddpg_arrival scenario=deception scenario.n_agents=$N algo=smaddpg \
    adversary_algo=ddpg +scenario.world.arrival_reward=true
  # session 11: its cooperators against the arrival-reward DDPG adversary (which learned to follow DDPG cooperators
  # onto the goal); the README's row used seed 2's adversary, the only arrival DDPG-vs-DDPG checkpoint kept
  $PY -m smaddpg_trl.evaluate run_dir=outputs/exp9/deception_n${N}_smaddpg_vs_ddpg_arrival/seed$s \
    adversary=outputs/exp9/deception_n${N}_ddpg_vs_ddpg_arrival/seed$s out=eval_vs_ddpg_arrival_adversary.json | tail -n 1
  # the paper's alternation; evaluated at both scales (the run's own eval.json is at N=12)
  train communication_alt_smaddpg scenario=communication schedule=alternate_6_12 algo=smaddpg
  $PY -m smaddpg_trl.evaluate run_dir=outputs/exp9/communication_alt_smaddpg/seed$s n_agents=6 out=eval_n6.json | tail -n 1
done
