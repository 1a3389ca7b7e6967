# @package _global_
# scenario=communication_mpe takes communication's collision-free recipe too
defaults:
  - collision_free_communication
