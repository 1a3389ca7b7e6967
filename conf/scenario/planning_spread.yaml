# planning with MPE's cooperative-navigation task reward (simple_spread) on eq. 20's terms, for every algorithm:
# one team number, the mean over targets of -d(target, closest UAV) / 100 + r_a while covered, plus each UAV's safety terms
defaults:
  - planning
  - _self_
world:
  coverage_reward: true
