# Six quadrotors on a ring carry a payload sized to the team (0.57 kg per UAV, as in
# Section V) along the Section V path; the formation is a regular hexagon, its radius
# capped at 0.6 of the cable length (8.4 m) so that every cable can lift.
description: "Six tethered quadrotors on a ring, a 3.4 kg payload, the Section V path"
duration: 140.0
team:
  generate: {size: 6, graph: ring, start_spread: 6.0, seed: 2}
coordination: !SelfTriggered
  k: 0.5
  trigger: !RestartingClock {alpha: 0.5, beta: 2.0}
# Nothing is integrated (the Diagram has no continuous state): a fixed-step scheme sets
# the witnesses' isolation window, 0.01 * accuracy * max_step_size (1e-9 s).
simulator: {integration_scheme: runge_kutta2}
output:
  log_period: 0.05
  compare_continuous: false
transport:
  formation: []
  payload: {mass: 3.4}
  path: {start_altitude: 10.6}
