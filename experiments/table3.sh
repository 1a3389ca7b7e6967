#!/usr/bin/env bash
# Paper Table 3, physical deception: SMADDPG and DDPG cooperators, each against a DDPG and a SMADDPG adversary
# trained in the same run, at N = 6 and 12; the cross-play of SMADDPG's cooperators against the adversary trained
# against DDPG cooperators (it learned to follow them); the same four pairings with eq. 18's arrival term in the task
# reward (N = 6); and what the reward makes optimal for scripted policies (rewards.md).
#   bash experiments/table3.sh          (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  for n in 6 12; do
    for a in smaddpg ddpg; do
      for b in ddpg smaddpg; do
        train table3/n${n}_${a}_vs_${b} $s scenario=deception scenario.n_agents=$n algo=$a adversary_algo=$b
      done
    done
    evaluate table3/n${n}_smaddpg_vs_ddpg $s eval_vs_ddpg_adversary.json \
      adversary=$OUT/table3/n${n}_ddpg_vs_ddpg/seed$s
  done
  for a in smaddpg ddpg; do
    for b in ddpg smaddpg; do
      train table3/n6_${a}_vs_${b}_arrival $s scenario=deception algo=$a adversary_algo=$b \
        +scenario.world.arrival_reward=true
    done
  done
  evaluate table3/n6_smaddpg_vs_ddpg_arrival $s eval_vs_ddpg_adversary.json \
    adversary=$OUT/table3/n6_ddpg_vs_ddpg_arrival/seed$s
done
mkdir -p "$RESULTS/table3"
$PY experiments/rewards.py --episodes "$([ "${QUICK:-0}" = 1 ] && echo 32 || echo 256)" > "$RESULTS/table3/rewards.md"
$PY experiments/table.py "$RESULTS/table3"
