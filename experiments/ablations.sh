#!/usr/bin/env bash
# What SMADDPG's parts contribute, with the flight controllers unchanged.
# - Assignment (evaluation only, on the trained SMADDPG runs): the learned global network against a random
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
  train table3/n12_smaddpg_vs_ddpg $s scenario=deception scenario.n_agents=12 algo=smaddpg adversary_algo=ddpg
  for m in random nearest hungarian; do
    evaluate table3/n6_smaddpg_vs_ddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
    evaluate table3/n12_smaddpg_vs_ddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
    evaluate planning/n6_smaddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
  done
  for m in random nearest oracle; do
    evaluate fig10/n6_smaddpg $s eval_assign_$m.json assign=$m seed=$EVAL_SEED
  done
  train ablations/deception_n6_no_sync $s $dec algo.central_tau=0
  train ablations/deception_n6_no_memory $s $dec algo.memory=round
  train ablations/deception_n6_shared_params $s $dec algo.share_params=true
done
# planning's lighter eq.-10 fit (planning.sh's n6_smaddpg_global2) in deception, not a default; then each run's
# greedy assignment decoded in its 6 agent orders, the best-scored kept (assign=orders)
for s in $SEEDS; do
  full_only ablations/deception_n6_global2 $s scenario=deception scenario.n_agents=6 algo=smaddpg \
    adversary_algo=ddpg algo.global_updates=2 algo.global_lr=5e-4
  [ "${QUICK:-0}" = 1 ] || evaluate ablations/deception_n6_global2 $s eval_orders_heldout.json assign=orders \
    seed=$EVAL_SEED
done
$PY experiments/saturation.py "$POLICIES"/ablations/*/seed* > "$RESULTS/ablations/saturation.md"
$PY experiments/table.py "$RESULTS/ablations"
