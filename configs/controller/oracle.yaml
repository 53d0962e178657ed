# Model-based oracle: exact-model feedback linearisation designed for the sampled plant
# (agents.control.oracle.DiscreteFeedbackLinearization), the best-achievable reference row.
#   x_r, q_r from the flat inverse of the plant (y_r .. y_r''' from the observation);
#   exact zero-order-hold discretisation of the linear part (the electrical pole, c_R dt = 2 on
#   dawson1994, is handled exactly); the gravity term enters the error model exactly through its
#   secant slope, and Ackermann's formula places the poles of the sampled error loop every period:
#   u_k = q_ff,k - K_k (x_k - x_r,k) [- g (Q(u_{k-1}) - u_{k-1})].
# Same sampling and quantizer as every controller; the plant parameters are the preset below.
kind: oracle
plant: dawson1994           # the model; use "paper" (or "env") when simulating the paper preset
poles: [-60.0, -60.0, -60.0] # continuous poles (1/s) -> z = exp(s dt) = 0.549 at dt = 0.01.
                            #   Sweep on dawson1994 (quantizer on, x0 = (0.1,0.1,0.1), 40 s, no error feedback),
                            #   max |e| after 20 s / peak |u|: -20: 6.2e-3 / 6.0e3; -40: 8.7e-4 / 5.9e3;
                            #   -60: 3.8e-4 / 1.0e4; -80: 2.3e-4 / 2.3e4; deadbeat (z = 0): 4.4e-5 / 2.4e5.
                            #   -60 keeps peak |u| at the level the tracking itself needs (~6e3).
discrete_poles: null        # e.g. [0, 0, 0] for deadbeat (overrides poles)
integral: false             # true adds an error sum (then 4 poles); it raises peak |u| 5x for 2x accuracy
slope_feedforward: true     # correct the held feed-forward for the slope of q_r over the period
quantizer_error_feedback: 1.0 # g: subtract last period's quantization error Q(u_{k-1}) - u_{k-1} (obs[9]),
                            #   first-order noise shaping; 3x smaller error after T_j (dawson1994 3.8e-4 -> 1.2e-4)
u_limit: 1.0e6              # rad/s^3 (also capped at the environment's u_max)
current_limit: auto         # current-limited drive: on where the env monitors limits (RL ids), off on the
                            #   reproduction id; u clamped to c x2 +- r I_lim/M (v to K_B x2 +- R I_lim), "off" or A
current_margin: 0.7         # I_lim = 0.7 x the env's hard current limit (4.8 A -> 3.36 A): the model's R, K_B may be
                            #   30 % off on the Robust id. Reference episodes (seed 0, 20) ended by a limit:
                            #   RL-v0 17 (no limiting) -> 0 (0.85, 0.7); Robust 12 -> 6 (0.85) -> 1 (0.7)
dt: 0.01                    # replaced by the environment's control period (agents.experiments.rollout)
