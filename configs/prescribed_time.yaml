# Run: the prescribed-time controller on the reproduction setting (dawson1994, quantizer on,
# dt = 0.01 s); T_j is the environment's (the controller takes it with predefined_time: env).
# predef sweep-tj --config configs/prescribed_time.yaml --tj 0.5 1 2 5 10 20 --n 1000 --out runs/pt_tj
description: "Prescribed-time controller on the consistent dawson1994 plant"
env:
  plant: dawson1994
  quantizer: {rho: 0.96, u_min: 0.99}
  dt: 0.01
  t_final: 40.0
  predefined_time: 20.0
  reference: sine
controller: controller/prescribed_time.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
