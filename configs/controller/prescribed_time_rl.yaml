# Prescribed-time tracking (agents.control.prescribed_time.PrescribedTimeTracking): T_j is the
# settling time. A time-base generator shapes the output error e_0 (1 - xi(t/T_b)) to 0 at
# T_b = base_fraction T_j; the oracle's sampled feedback-linearising law tracks the shaped
# reference with its poles scaled by Song et al.'s gain mu(t) = (T_b/(T_b - t))^h, capped at
# gain_cap and held from T_b on. docs/prescribed_time.md explains each choice.
# For predef_env/QuantizedElectromechRL-v0 (exact nominal model, 24 V, 4.8 A): the drive's
# current clamp at 95 % of the limit (the oracle's 70 % leaves room for the Robust id's
# parameter errors); measured peak |I| 94.8 % of the limit on 300 starts at T_j = 0.5 and 1 s.
kind: prescribed_time
predefined_time: env        # T_j (s) or "env": the environment's T_j (what the metrics judge)
base_fraction: 0.95         # T_b = 0.95 T_j: the current clamp at 95 % leaves the loop little lag to absorb
profile: quintic            # smooth step of the shaping (C2; peak acceleration 5.77 e_0/T_b^2)
gain_exponent: 2.0          # h of mu(t)
gain_cap: 5.0               # mu <= 5 (poles -60 -> -300 1/s, z = 0.05 at dt 0.01); held after T_b
tracking:                   # the tracking law: oracle settings (configs/controller/oracle.yaml)
  plant: dawson1994         # nominal model (the design model; errors are what the gain is for)
  poles: [-60.0, -60.0, -60.0]
  quantizer_error_feedback: 1.0
  current_limit: auto       # the drive's current clamp on the RL ids (off on the reproduction id)
  current_margin: 0.95      # I_lim = 0.95 x 4.8 A (x (1 - f) under a parameter randomisation f)
dt: 0.01                    # replaced by the environment's control period
