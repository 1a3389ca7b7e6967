# communication with eq. 18's arrival term beside MPE's distance term in the task reward, for every algorithm and side
defaults:
  - communication
  - _self_
world:
  arrival_reward: true
