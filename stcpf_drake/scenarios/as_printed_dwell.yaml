# Eq. (5) as printed, but when a UAV chatters (over 100 broadcasts per second)
# a 10 ms minimum inter-event time is imposed from then on and recorded.
description: "Section IV team, eq. (5) with absolute time, 10 ms dwell once it chatters"
duration: 30.0
team:
  start_times: [2.0, 4.0, 7.0]
  edges: [[1, 2], [2, 3]]
coordination: !SelfTriggered
  k: 0.5
  trigger: !AsPrinted {alpha: 0.5, beta: 2.0}
  chattering: {max_rate: 100.0, window: 0.5, action: dwell, dwell: 0.01}
