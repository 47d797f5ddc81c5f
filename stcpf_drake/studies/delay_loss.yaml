# The experiment's timing under 0-300 ms of delay and 0-50 % packet loss.
description: "the experiment's timing under 0-300 ms of delay and 0-50 % packet loss (16 runs)"
base: experiment_timing
overrides: {network: !Lossy {seed: 1}}
grid:
  network.delay: [0.0, 0.1, 0.2, 0.3]
  network.loss: [0.0, 0.1, 0.25, 0.5]
workers: 2
