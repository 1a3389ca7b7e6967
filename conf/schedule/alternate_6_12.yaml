# the paper's alternation (Fig. 11): N = 6 * floor((E mod 600) / 300) + 6
defaults:
  - base_schedule
  - _self_
name: alternate_6_12
phases: [[6, 300], [12, 300]]
cycle: true
