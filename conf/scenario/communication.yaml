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
world:
  # MPE's simple_speaker_listener, N times: one speaker slot per listener, rewarded by that listener's -d, for every
  # algorithm (scenario=communication_arrival adds eq. 18's r_a; speaker_per_listener=false: one speaker, every
  # listener's message, the listeners' mean reward)
  speaker_per_listener: true
  arrival_reward: false
