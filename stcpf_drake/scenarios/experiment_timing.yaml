# The coordination of Section V alone (no physics): starts 37.4, 43.5 and 49.7 s, 160 s.
description: "Section V timing, coordination only (the physics feeds nothing back into gamma)"
duration: 160.0
team:
  start_times: [37.4, 43.5, 49.7]
  edges: [[1, 2], [2, 3]]
coordination: !SelfTriggered
  k: 0.5
  trigger: !RestartingClock {alpha: 0.5, beta: 2.0}
output:
  compare_continuous: false
  figures: false
