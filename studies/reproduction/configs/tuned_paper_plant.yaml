# Run: the tuned controller (configs/controller/tuned.yaml, found for dawson1994) on the
# printed plant preset, for the T_j sweeps and the generalisation study (docs/REPRODUCTION.md).
description: "Tuned Zhang & Yu controller on the printed paper plant preset"
env:
  plant: paper
  quantizer: {rho: 0.96, u_min: 0.99}
  dt: 0.01
  t_final: 40.0
  predefined_time: 14.68
  reference: sine
controller: ../../configs/controller/tuned.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
