defaults:
  - base_scenario
  - _self_
name: deception
n_agents: 6
max_agents: null   # null: the schedule's largest scale
