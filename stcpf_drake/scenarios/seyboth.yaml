# Seyboth et al. 2013 (ref. [18]): |e_i| >= c0 + c1 exp(-rate t). Zeno-free
# for c0 > 0, or for c0 = 0 with 0 < rate < rho2(L) (= 1 for the path of 3).
description: "Section IV team, Seyboth threshold c0 + c1 exp(-rate t)"
duration: 30.0
team:
  start_times: [2.0, 4.0, 7.0]
  edges: [[1, 2], [2, 3]]
coordination: !SelfTriggered
  k: 0.5
  trigger: !Seyboth {c0: 0.001, c1: 0.5, rate: 0.5}
