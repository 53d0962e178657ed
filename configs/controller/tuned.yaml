# Tuned parameters of the Zhang & Yu (2024) controller for the dawson1994 plant at dt = 0.01 s
# with the hysteresis quantizer (rho 0.96, u_min 0.99). Found by
#   python studies/controller_tuning/run.py --out results/controller_tuning --write-configs
# (search log and scores: results/controller_tuning/; analysis: docs/REPRODUCTION.md).
# Same structure and networks as configs/controller/paper.yaml; only the constants differ.
m: 3
p: 0.003304
predefined_time: 14.68
a:
- 248.7
- 51.67
- 71.84
d:
- 0.001596
- 0.01025
- 0.02722
lambda:
- 1.099
- 0.051
- 0.00828
eta_hat0:
- 4.0
- 2.0
- 3.0
epsilon: 0.0005795
rbf:
  n_centres: 6
  low: -2.0
  high: 2.0
  width: 2.0
reference:
  kind: sine
  amplitude: 1.0
  omega: 1.0
  phase: 0.0
  offset: 0.0
zeta_m_switch: true
x1_includes_eta: false
eta_scheme: semi_implicit
