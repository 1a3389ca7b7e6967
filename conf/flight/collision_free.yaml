# @package _global_
# python -m smaddpg_trl.train scenario=planning flight=collision_free
# The recipe for a learned policy that flies collision-free on its own (evaluation runs it alone, no filter):
# the RVO filter as a training teacher, imitation of its labels, near-miss replay (smaddpg_trl/flight.py).
# Every key can still be overridden on the command line.
scenario:
  world:
    arrival_needs_clearance: true   # eq. 18's +30 only for a UAV in no real contact
    adversary_contacts: true        # deception: the adversary pays eq. 17's -20 a step in contact too
algo:
  hidden: 128                       # the local networks (64 is the paper's width)
flight:
  teacher: rvo                      # label every UAV's greedy command with the RVO filter's output and fly
  teacher_label: greedy             # the filtered command in half the start-state groups
  teacher_margin: 8.0               # the filter keeps 8 m beyond contact ...
  teacher_horizon: 15.0             # ... over a 15 s look-ahead
  near_miss_priority: 5             # replay steps with a real or pseudo-collision 5x as often
  algo:
    teacher_weight: 1.0             # imitate the filter's labels (DDPG from demonstrations, TD3+BC scaling)
    teacher_intervention_weight: 10 # ... 10x on the samples whose command the filter changed
  adversary_algo:                   # deception's adversary learns from the same teacher (its own RVO labels)
    teacher_weight: 1.0
    teacher_intervention_weight: 10
