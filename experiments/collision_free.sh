#!/usr/bin/env bash
# Issue 11's classical baseline rows: Hungarian assignment + reciprocal velocity obstacles (avoid=rvo) or the
# earlier short-range repulsion (avoid=repulse), 1000 episodes, seed 12345, into experiments/results/issue11/.
#   bash experiments/collision_free.sh [N=6]        (HARD=1: N = 12 and moving-target worlds; TRAIN=1: part 2 runs;
#                                                    WIDE=1: the RVO with a 5 m and an 8 m margin, 15 s horizon;
#                                                    FLIGHT=1: session 19's flight=collision_free runs, seeds 0-2)
set -euo pipefail
N=${1:-6}; PY=${PY:-.venv/bin/python}; D=experiments/results/issue11
mkdir -p $D
for sc in planning deception communication; do
  for a in rvo repulse; do
    f=$D/scripted_${sc}_n${N}_${a}.json
    [ -f $f ] || $PY -m smaddpg_trl.evaluate policy=scripted scenario=$sc n_agents=$N avoid=$a out=$f | tail -c 200
  done
done
# harder worlds (part 4): N = 12, moving targets and 8 obstacles
if [ "${HARD:-0}" = 1 ]; then
  for a in rvo repulse; do
    f=$D/scripted_planning_n12_${a}.json
    [ -f $f ] || $PY -m smaddpg_trl.evaluate policy=scripted scenario=planning n_agents=12 avoid=$a out=$f | tail -c 200
    f=$D/scripted_planning_n6_moving8_${a}.json
    [ -f $f ] || $PY -m smaddpg_trl.evaluate policy=scripted scenario=planning n_agents=6 avoid=$a \
      world=moving_targets=true,n_obstacles=8,max_obstacles=8 out=$f | tail -c 200
  done
fi
# (session 20: deception's scripted adversary flies the same avoidance as the cooperators; the records from before,
# when it flew repulsion under avoid=rvo too, are kept as scripted_deception_n6_rvo*_adv_repulse.json)
# sessions 18 / 19: the RVO with a 5 m / an 8 m margin (the teacher's in flight=collision_free) and a 15 s horizon
# (rvo_margin / rvo_horizon; the rows above: 1 m, 10 s); communication at 5 m only
if [ "${WIDE:-0}" = 1 ]; then
  for m in 5 8; do
    scs="planning deception"; [ $m = 5 ] && scs="$scs communication"
    rvo="avoid=rvo rvo_margin=$m rvo_horizon=15"
    for sc in $scs; do
      f=$D/scripted_${sc}_n${N}_rvo_m${m}h15.json
      [ -f $f ] || $PY -m smaddpg_trl.evaluate policy=scripted scenario=$sc n_agents=$N $rvo out=$f | tail -c 200
    done
    f=$D/scripted_planning_n12_rvo_m${m}h15.json
    [ -f $f ] || $PY -m smaddpg_trl.evaluate policy=scripted scenario=planning n_agents=12 $rvo out=$f | tail -c 200
    f=$D/scripted_planning_n6_moving8_rvo_m${m}h15.json
    [ -f $f ] || $PY -m smaddpg_trl.evaluate policy=scripted scenario=planning n_agents=6 $rvo \
      world=moving_targets=true,n_obstacles=8,max_obstacles=8 out=$f | tail -c 200
  done
fi
# session 19: the measured recipe (conf/flight/collision_free.yaml), seeds 0-2 (since session 20 the preset also teaches
# deception's adversary and makes it pay for contacts: records dec_flightcf2_s*); the planning and deception seed-0
# runs also at N = 12 and with moving targets + 8 obstacles (evaluation only). Two runs side by side: ~20-35 min each.
if [ "${FLIGHT:-0}" = 1 ]; then
  flight() {  # name seed overrides...
    local d=outputs/exp11/$1/seed$2; shift 2
    [ -f $d/eval.json ] || $PY -m smaddpg_trl.train scenario.n_agents=$N algo=smaddpg flight=collision_free "$@" \
      trainer.threads=1 trainer.progress=false hydra.run.dir=$d
  }
  for s in 0 1 2; do
    flight planning_n${N}_flight_cf $s scenario=planning seed=$s
    flight deception_n${N}_flight_cf $s scenario=deception adversary_algo=ddpg seed=$s
    # communication, session 22: the filter at the classical baseline's 1 m / 10 s, no near-miss replay, the greedy
    # label (the preset's communication recipe since session 24 is the same with the return label, below)
    flight communication_n${N}_flight_cf_m1 $s scenario=communication flight.teacher_label=greedy seed=$s
  done
  # sessions 22-23: communication over seeds 0-4 (the headline recipe beside it for the paired comparison); session
  # 23's label: the filter on the greedy command inside the goal's arrival radius, on straight flight at it outside
  # (conf/flight_scenario/collision_free_communication.yaml: the 1 m filter, no near-miss replay, the return label)
  for s in 0 1 2 3 4; do
    d=outputs/exp11/communication_n${N}_headline/seed$s
    [ -f $d/eval.json ] || $PY -m smaddpg_trl.train scenario=communication scenario.n_agents=$N algo=smaddpg seed=$s \
      trainer.threads=1 trainer.progress=false hydra.run.dir=$d
    flight communication_n${N}_flight_cf_return $s scenario=communication seed=$s
  done
  for sc in planning deception; do
    d=outputs/exp11/${sc}_n${N}_flight_cf/seed0
    [ -f $d/eval_n12.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d n_agents=12 out=eval_n12.json
    [ -f $d/eval_moving8.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d world=n_obstacles=8,moving_targets=true \
      out=eval_moving8.json
  done
fi
# part 2's first experiment: the planning flight reward with and without eq. 18's arrival needing clearance
# (world.arrival_needs_clearance), trained and evaluated (eval.json has the safety record)
if [ "${TRAIN:-0}" = 1 ]; then
  for s in 0 1; do
    for c in false true; do
      d=outputs/exp11/planning_n${N}_clear_${c}/seed$s
      [ -f $d/eval.json ] || $PY -m smaddpg_trl.train scenario=planning scenario.n_agents=$N algo=smaddpg seed=$s \
        +scenario.world.arrival_needs_clearance=$c trainer.threads=1 trainer.progress=false hydra.run.dir=$d
    done
  done
  # session 9: a heavier contact penalty and 8 obstacles (seed 0); 128-wide local networks (seeds 0, 1)
  for v in "col50 +scenario.world.r_col=-50 0" "obs8 +scenario.world.n_obstacles=8 0" "h128 algo.hidden=128 0" \
           "h128 algo.hidden=128 1"; do
    set -- $v; d=outputs/exp11/planning_n${N}_clear_$1/seed$3
    [ -f $d/eval.json ] || $PY -m smaddpg_trl.train scenario=planning scenario.n_agents=$N algo=smaddpg seed=$3 \
      +scenario.world.arrival_needs_clearance=true $2 trainer.threads=1 trainer.progress=false hydra.run.dir=$d
  done
  # session 10: 128 wide seed 2, 256 wide, the closest-approach features in the observation; then communication
  # and deception with the arrival needing clearance (SMADDPG)
  clear() {  # name seed overrides...
    local d=outputs/exp11/$1/seed$2; shift 2
    [ -f $d/eval.json ] || $PY -m smaddpg_trl.train scenario.n_agents=$N algo=smaddpg \
      +scenario.world.arrival_needs_clearance=true "$@" trainer.threads=1 trainer.progress=false hydra.run.dir=$d
  }
  clear planning_n${N}_clear_h128 2 scenario=planning seed=2 algo.hidden=128
  clear planning_n${N}_clear_h256 0 scenario=planning seed=0 algo.hidden=256
  clear planning_n${N}_clear_h128_cf 0 scenario=planning seed=0 algo.hidden=128 +scenario.world.contact_features=true
  clear communication_n${N}_smaddpg_clear 0 scenario=communication seed=0
  clear deception_n${N}_smaddpg_clear 0 scenario=deception adversary_algo=ddpg seed=0
  # the 128-wide runs in the harder worlds and with the RVO safety filter (evaluation only)
  hard="world=n_obstacles=8,moving_targets=true"
  for s in 0 1 2; do
    d=outputs/exp11/planning_n${N}_clear_h128/seed$s
    [ -f $d/eval_rvo_filter.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d safety_filter=rvo out=eval_rvo_filter.json
    [ -f $d/eval_n12.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d n_agents=12 out=eval_n12.json
    [ -f $d/eval_n12_rvo_filter.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d n_agents=12 safety_filter=rvo \
      out=eval_n12_rvo_filter.json
    [ -f $d/eval_moving8.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d $hard out=eval_moving8.json
    [ -f $d/eval_moving8_rvo_filter.json ] || $PY -m smaddpg_trl.evaluate run_dir=$d $hard safety_filter=rvo \
      out=eval_moving8_rvo_filter.json
  done
  # session 11: the RVO filter as a training teacher (trainer.teacher=rvo), evaluated alone (the run's eval.json)
  clear planning_n${N}_teach_executed_w04 0 scenario=planning seed=0 algo.hidden=128 flight.teacher=rvo \
    flight.teacher_label=executed flight.algo.teacher_weight=0.4
  clear planning_n${N}_teach_greedy_w1 0 scenario=planning seed=0 algo.hidden=128 flight.teacher=rvo \
    flight.algo.teacher_weight=1.0
  clear planning_n${N}_teach_greedy_w4 0 scenario=planning seed=0 algo.hidden=128 flight.teacher=rvo \
    flight.algo.teacher_weight=4.0
  # session 12 (the compiled update): the greedy-label teacher's seed 2, and 256-wide local networks with it
  clear planning_n${N}_teach_greedy_w1 2 scenario=planning seed=2 algo.hidden=128 flight.teacher=rvo \
    flight.algo.teacher_weight=1.0
  clear planning_n${N}_teach_greedy_w1_h256 0 scenario=planning seed=0 algo.hidden=256 flight.teacher=rvo \
    flight.algo.teacher_weight=1.0
  # session 13: the filter's interventions as a cost in the cooperators' stored reward (trainer.intervention_cost)
  clear planning_n${N}_intervention10 0 scenario=planning seed=0 algo.hidden=128 flight.teacher=rvo \
    flight.intervention_cost=10 flight.algo.teacher_weight=0.0 flight.teacher_envs=0.0
  clear planning_n${N}_teach_greedy_w1_intervention10 0 scenario=planning seed=0 algo.hidden=128 flight.teacher=rvo \
    flight.intervention_cost=10 flight.algo.teacher_weight=1.0
  # session 14: the arrival term only outside every critical zone (+scenario.world.arrival_needs_margin), alone and
  # with the greedy-label teacher
  clear planning_n${N}_margin_h128 0 scenario=planning seed=0 algo.hidden=128 +scenario.world.arrival_needs_margin=true
  clear planning_n${N}_margin_teach_greedy_w1 0 scenario=planning seed=0 algo.hidden=128 \
    +scenario.world.arrival_needs_margin=true flight.teacher=rvo flight.algo.teacher_weight=1.0
  d=outputs/exp11/deception_n${N}_smaddpg_teach/seed0
  [ -f $d/eval.json ] || $PY -m smaddpg_trl.train scenario=deception scenario.n_agents=$N algo=smaddpg \
    adversary_algo=ddpg flight.teacher=rvo flight.algo.teacher_weight=1.0 seed=0 trainer.threads=1 trainer.progress=false \
    hydra.run.dir=$d
fi
