# Run: the physically consistent plant (dawson1994), quantizer on, dt = 0.01 s, the tuned
# controller (configs/controller/tuned.yaml, found by studies/controller_tuning/run.py).
# T_j below is the tuned controller's own predefined time (<= the paper's 20 s).
# predef simulate --config configs/tuned.yaml --out runs/tuned
description: "Tuned Zhang & Yu controller on the consistent dawson1994 plant"
env:
  plant: dawson1994
  quantizer: {rho: 0.96, u_min: 0.99}
  dt: 0.01
  t_final: 40.0
  predefined_time: 14.68
  reference: sine
controller: controller/tuned.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
