#!/usr/bin/env bash
# What SMADDPG's parts contribute, with the flight controllers unchanged.
# - Assignment (evaluation only, on the trained SMADDPG runs): the learned global network (decoded in every agent
#   order, the best-scored kept; assign=index: in the index order only) against a random
#   assignment, the nearest-free rule and the Hungarian optimum (deception at N = 6 and 12, planning), and against
#   the right targets read from the speaker's slots (communication: assign=oracle, a centralised planner told the
#   goals).
# - Training: no central sync (algo.central_tau=0), no elite memory (algo.memory=round: eq. 10 on the latest round
#   alone), one shared local network (algo.share_params=true); communication without the speaker's slots in the
#   global network's input is fig10.sh's n6_smaddpg_no_context.
# Every file on the held-out evaluation seed ($EVAL_SEED). Trains the SMADDPG rows of table3/planning/fig10 first
# where those entries have not.
#   bash experiments/ablations.sh       (QUICK=1: seed 0, a short budget, under outputs/quick/)
cd "$(dirname "$0")/.." && . experiments/lib.sh
dec="scenario=deception algo=smaddpg adversary_algo=ddpg"
for s in $SEEDS; do
  train table3/n6_smaddpg_vs_ddpg $s scenario=deception scenario.n_agents=6 algo=smaddpg adversary_algo=ddpg
  train planning/n6_smaddpg $s scenario=planning algo=smaddpg
  train fig10/n6_smaddpg $s scenario=communication algo=smaddpg
  train fig10/n6_smaddpg_no_context $s scenario=communication algo=smaddpg algo.global_context=false
  train table3/n12_smaddpg_vs_ddpg $s scenario=deception scenario.n_agents=12 algo=smaddpg adversary_algo=ddpg
  for m in random nearest hungarian index; do
    evaluate table3/n6_smaddpg_vs_ddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
    evaluate table3/n12_smaddpg_vs_ddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
    evaluate planning/n6_smaddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
  done
  for m in random nearest oracle; do
    evaluate fig10/n6_smaddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
  done
  evaluate fig10/n6_smaddpg_no_context $s eval_assign_index.json assign=index seed=$EVAL_SEED
  train ablations/deception_n6_no_sync $s $dec algo.central_tau=0
  train ablations/deception_n6_no_memory $s $dec algo.memory=round
  train ablations/deception_n6_shared_params $s $dec algo.share_params=true
done
# the full row at Table 1's eq.-10 rates (8 steps a round at lr 1e-3, the default before ab62c03): its assignment
# beside the default fit's
for s in $SEEDS; do
  full_only ablations/deception_n6_fit8 $s $dec algo.global_updates=8 algo.global_lr=1e-3
done
$PY experiments/saturation.py "$POLICIES"/ablations/*/seed* > "$RESULTS/ablations/saturation.md"
$PY experiments/table.py "$RESULTS/ablations"
