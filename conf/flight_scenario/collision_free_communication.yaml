# @package _global_
# Applied on top of conf/flight/collision_free.yaml when scenario=communication (conf/config.yaml picks
# flight_scenario=${flight}_${scenario} where such a file exists). Listeners share landmarks inside their 10 m
# arrival radius, so the greedy label never tells a listener that dodged to fly back; `return` labels it with the
# filter on straight flight at its goal outside that radius.
flight:
  teacher_label: return     # greedy inside the observed goal's arrival radius, straight at that goal outside it
  teacher_margin: 1.0       # 1 m beyond contact: two listeners on one landmark cannot keep 8 m
  teacher_horizon: 10.0
  near_miss_priority: 1     # no near-miss replay: most communication steps are near misses
