# Run: configs/dawson1994.yaml under a realistic armature-voltage limit |v0| <= 24 V, i.e.
# u_max = v0_max / (M L) = 24 / (0.06420 kg m^2/(N m/A) * 0.025 H) = 14953 rad/s^3 (the env
# clips u there). The analytic controller's first samples reach ~3.5e4 rad/s^3 (56 V) on this
# plant, so its peaks are cut and its guarantee does not apply; tracking y_r = sin t needs
# ~5800 rad/s^3 (9.4 V) of feed-forward, well inside the limit.
# Used by studies/rl_baselines/grid.yaml and studies/rl_baselines/summarise.py (the v0_max rows).
description: "Paper controller on the consistent dawson1994 plant, |v0| <= 24 V"
env:
  plant: dawson1994
  quantizer: {rho: 0.96, u_min: 0.99}
  dt: 0.01
  t_final: 40.0
  predefined_time: 20.0
  reference: sine
  v0_max: 24.0
controller: ../controller/paper.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
