# Team size from 3 to 1000 on ring and random geometric graphs, 20 s of mission time.
# RK2 at a fixed step is exact for the clocks (their integrand is affine in t between
# packets) and cheaper than RK3; the team's log is sampled at 10 Hz, not every step.
# Seed 25 makes every random geometric graph connected; its radius shrinks with the team
# (0.35, 0.2, 0.1 for 100, 300 and 1000 UAVs) so that the mean degree stays about 29.
# Above 3 UAVs the team runs in the `team` layout (team.layout: auto).
description: "3 to 1000 UAVs on ring and random geometric graphs, 20 s (12 runs)"
base: paper_simulation
overrides: {duration: 20.0, output.compare_continuous: false, output.log_period: 0.1,
            simulator.integration_scheme: runge_kutta2, team.generate.seed: 25}
grid:
  - team.generate.size: [3, 10, 30, 100]
    team.generate.graph: [ring, random_geometric]
    team.generate.radius: [0.35]
  - team.generate.size: [300]
    team.generate.graph: [ring, random_geometric]
    team.generate.radius: [0.2]
  - team.generate.size: [1000]
    team.generate.graph: [ring, random_geometric]
    team.generate.radius: [0.1]
workers: 2
