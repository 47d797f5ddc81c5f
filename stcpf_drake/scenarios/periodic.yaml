# Broadcast every 0.1 s (the experiment's control period): the baseline the
# paper compares its broadcast counts against.
description: "Section IV team, periodic broadcasting every 0.1 s"
duration: 30.0
team:
  start_times: [2.0, 4.0, 7.0]
  edges: [[1, 2], [2, 3]]
coordination: !Periodic
  k: 0.5
  period: 0.1
