# @package _global_
# Applied on top of conf/flight/collision_free.yaml when scenario=communication (conf/config.yaml picks
# flight_scenario=${flight}_${scenario} when such a file exists). The measured communication recipe (issue 11,
# session 23-24, README "Collision-free flight"): listeners share landmarks inside their 10 m arrival radius, so the
# greedy label never tells a listener that dodged to fly back; `return` labels it with the filter on straight flight
# at its goal outside that radius. Every key can still be overridden on the command line.
trainer:
  teacher_label: return     # greedy inside the observed goal's arrival radius, the RVO filter on straight flight
                            # at that goal outside it (smaddpg_trl/scripted.py Teacher._preferred)
  teacher_margin: 1.0       # 1 m beyond contact: two listeners on one landmark cannot keep 8 m
  teacher_horizon: 10.0
  near_miss_priority: 1     # no near-miss replay: most communication steps are near misses
