# The continuous protocol (3): every UAV knows its neighbours' gamma at every instant.
description: "Section IV team, continuous protocol (3), k_c = 0.5"
duration: 30.0
team:
  start_times: [2.0, 4.0, 7.0]
  edges: [[1, 2], [2, 3]]
coordination: !Continuous
  k: 0.5
