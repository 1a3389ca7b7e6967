defaults:
  - base_scenario
  - _self_
name: communication
n_agents: 6
max_agents: null   # null: the schedule's largest scale
# the speaker's first message reaches the listeners at step 1 (the reset observation has none),
# so the global network assigns the targets then
assign_step: 1
# no safety terms in the task reward: the scenario's own default (MPE's speaker-listener has no collisions).
# SMADDPG's flight reward keeps them, and collisions are still counted in metrics.csv.
