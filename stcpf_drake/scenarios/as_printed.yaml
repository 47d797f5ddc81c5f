# Eq. (5) exactly as printed: the threshold decays with absolute time t. Once
# the thresholds are small and a late UAV joins, broadcasts chatter; the run
# stops with a message naming the UAV, the time and the rate.
description: "Section IV team, eq. (5) with absolute time: stops when it chatters"
duration: 30.0
team:
  start_times: [2.0, 4.0, 7.0]
  edges: [[1, 2], [2, 3]]
coordination: !SelfTriggered
  k: 0.5
  trigger: !AsPrinted {alpha: 0.5, beta: 2.0}
  chattering: {max_rate: 100.0, window: 0.5, action: stop}
