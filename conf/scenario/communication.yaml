defaults:
  - base_scenario
  - _self_
name: communication
n_agents: 6
max_agents: null   # null: the schedule's largest scale
# the speaker's first message reaches the listeners at step 1 (the reset observation has none),
# so the global network assigns the targets then
assign_step: 1
# MPE's speaker-listener has no collisions (collide=False), and with the safety terms in the *task*
# reward 6 listeners sharing 3 landmarks are penalised for being right (pseudo-collisions inside the
# arrival radius: -360 per episode vs about -20 for the goal term), which is what ranks SMADDPG's
# elite episodes. Off here: the task reward is -d(listener, goal) / 100. SMADDPG's flight reward keeps
# the safety terms, and collisions are still counted in metrics.csv.
world:
  safety_terms: false
