# What the snatch at lift-off and Fig. 14's tensions owe to the rope's stiffness: the
# paper's flight to 10 s after lift-off with the rope's E (on the nominal area of 4 mm)
# from a ninth of the default's to the datasheet's secant at 10 % of the rope's strength:
# EA 6.3 to 387 kN, k = EA / 14 m from 0.45 to 27.6 kN/m, the axial mode of a cable with
# its share of the payload, sqrt(k / m) / 2 pi, from 4.5 to 35 Hz. A 2 ms plant step for
# all (omega h = 0.44 on the stiffest). docs/studies.md shows the table it gives.
description: "the snatch at lift-off and the cables' tensions against the rope's stiffness, EA 6.3 to 387 kN (5 runs)"
base: paper_experiment
overrides: {duration: 65.0, transport.plant.time_step: 0.002}
grid:
  # 2.0e+9: the former default; 4.66e+9: AmSteel-Blue at the load it carries (the default);
  # 3.08e+10: AmSteel-Blue's secant at 10 % of its strength
  transport.cable.youngs_modulus: [5.0e+8, 2.0e+9, 4.66e+9, 1.0e+10, 3.08e+10]
workers: 2
