defaults:
  - base_schedule
  - _self_
name: fixed
phases: []   # always scenario.n_agents
