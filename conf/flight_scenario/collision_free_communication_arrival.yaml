# @package _global_
# scenario=communication_arrival takes communication's collision-free recipe too
defaults:
  - collision_free_communication
