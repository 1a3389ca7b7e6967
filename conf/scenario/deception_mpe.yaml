# deception with MPE's distance-only task reward (no eq. 18 arrival term), for every algorithm and side
defaults:
  - deception
  - _self_
world:
  arrival_reward: false
