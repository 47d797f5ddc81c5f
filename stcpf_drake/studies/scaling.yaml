# Team size from 3 to 100 on ring and random geometric graphs, 20 s of mission time.
# RK2 at a fixed step is exact for the clocks (their integrand is affine in t between
# packets) and cheaper than RK3; the team's log is sampled at 10 Hz, not every step.
# Seed 25 makes the random geometric graph of radius 0.35 connected at every size.
description: "3 to 100 UAVs on ring and random geometric graphs, 20 s (8 runs)"
base: paper_simulation
overrides: {duration: 20.0, output.compare_continuous: false, output.log_period: 0.1,
            simulator.integration_scheme: runge_kutta2, team.generate.radius: 0.35,
            team.generate.seed: 25}
grid:
  team.generate.size: [3, 10, 30, 100]
  team.generate.graph: [ring, random_geometric]
workers: 2
