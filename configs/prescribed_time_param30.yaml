# Run: as configs/prescribed_time.yaml with +-30 % errors of the ten Table 1 parameters, drawn
# per episode (param_randomization 0.3); the controller keeps the nominal dawson1994 model.
# predef sweep-tj --config configs/prescribed_time_param30.yaml --tj 0.5 1 2 5 10 20 --n 1000 --out runs/pt_tj30
description: "Prescribed-time controller, dawson1994 with +-30 % parameter errors"
env:
  plant: dawson1994
  quantizer: {rho: 0.96, u_min: 0.99}
  dt: 0.01
  t_final: 40.0
  predefined_time: 20.0
  reference: sine
  param_randomization: 0.3
controller: controller/prescribed_time.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
