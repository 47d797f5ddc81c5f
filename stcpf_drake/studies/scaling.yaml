# Team size from 3 to 100 on ring and random geometric graphs, 20 s of mission time.
base: paper_simulation
overrides: {duration: 20.0, output.compare_continuous: false, team.generate.radius: 0.35,
            team.generate.seed: 3}
grid:
  team.generate.size: [3, 10, 30, 100]
  team.generate.graph: [ring, random_geometric]
workers: 2
