#!/usr/bin/env bash
# Paper Table 3, physical deception, on the default task reward (MPE's distance terms + eq. 18's arrival term, the
# same for every algorithm and side): SMADDPG and DDPG cooperators, each against a DDPG and a SMADDPG adversary
# trained in the same run, at N = 6 and 12; SMADDPG's cooperators against the adversary trained in the DDPG-vs-DDPG
# run (cross-play); the same four pairings on MPE's distance-only reward (scenario=deception_mpe, N = 6, its own
# table); the N = 12 pairings where an actor saturated, again with algo.action_reg (table3_reg/); what the reward
# makes optimal for scripted policies (rewards.md); how saturated each greedy actor is (saturation.md).
#   bash experiments/table3.sh          (QUICK=1: seed 0, a short budget, under outputs/quick/)
#   ROWS=n6 bash experiments/table3.sh  (only N = 6 of the default-reward table)
cd "$(dirname "$0")/.." && . experiments/lib.sh
for s in $SEEDS; do
  for n in ${ROWS:-6 12}; do
    n=${n#n}
    for a in smaddpg ddpg; do
      for b in ddpg smaddpg; do
        train table3/n${n}_${a}_vs_${b} $s scenario=deception scenario.n_agents=$n algo=$a adversary_algo=$b
      done
    done
    for ev in eval_vs_ddpg_adversary.json:12345 eval_vs_ddpg_adversary_heldout.json:$EVAL_SEED; do
      evaluate table3/n${n}_smaddpg_vs_ddpg $s ${ev%:*} seed=${ev#*:} adversary=$OUT/table3/n${n}_ddpg_vs_ddpg/seed$s
    done
  done
done
[ -n "${ROWS:-}" ] && exit 0
for s in $SEEDS; do
  for a in smaddpg ddpg; do
    for b in ddpg smaddpg; do
      train table3_mpe/n6_${a}_vs_${b} $s scenario=deception_mpe algo=$a adversary_algo=$b
    done
  done
done
# Lowe et al.'s pre-tanh action penalty (algo.action_reg) for both sides, on the N = 12 pairing where a DDPG seed's
# actor saturated, and on the seed whose SMADDPG adversary saturated (table3_reg/)
reg="algo.action_reg=0.001 adversary_algo.action_reg=0.001"
for s in $SEEDS; do
  train table3_reg/n12_ddpg_vs_smaddpg $s scenario=deception scenario.n_agents=12 algo=ddpg adversary_algo=smaddpg $reg
done
full_only table3_reg/n12_smaddpg_vs_smaddpg 2 scenario=deception scenario.n_agents=12 \
  algo=smaddpg adversary_algo=smaddpg $reg
mkdir -p "$RESULTS/table3"
$PY experiments/rewards.py --episodes "$([ "${QUICK:-0}" = 1 ] && echo 32 || echo 256)" > "$RESULTS/table3/rewards.md"
$PY experiments/saturation.py "$POLICIES"/table3/*/seed* > "$RESULTS/table3/saturation.md"
$PY experiments/table.py "$RESULTS/table3"
$PY experiments/table.py "$RESULTS/table3_mpe"
$PY experiments/saturation.py "$POLICIES"/table3_reg/*/seed* > "$RESULTS/table3_reg/saturation.md"
$PY experiments/table.py "$RESULTS/table3_reg"
