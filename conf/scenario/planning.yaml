defaults:
  - base_scenario
  - _self_
name: planning
n_agents: 6
max_agents: null   # null: the schedule's largest scale
