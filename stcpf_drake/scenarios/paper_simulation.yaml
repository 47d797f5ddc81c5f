# Section IV of the paper: three UAVs, path graph 1-2-3, starts at 2, 4 and 7 s.
# The threshold's clock restarts at every broadcast (eq. 14); see as_printed.yaml
# for eq. (5) with absolute time.
description: "Section IV: self-triggered (restarting clock), k = 0.5, alpha = 0.5, beta = 2"
duration: 30.0
team:
  start_times: [2.0, 4.0, 7.0]   # one per UAV; UAV ids are 1-based in every output
  edges: [[1, 2], [2, 3]]       # undirected communication graph
coordination: !SelfTriggered    # !SelfTriggered | !Periodic | !Continuous
  k: 0.5
  trigger: !RestartingClock {alpha: 0.5, beta: 2.0}
