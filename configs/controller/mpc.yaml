# Model predictive control (agents.control.mpc.MPCController; docs/mpc.md): a linear time-varying
# MPC of the nominal plant sampled at dt, one condensed QP per period (agents.control.mpc_qp),
#   min  sum_k |x_k - x_r,k|^2_W + |x_N - x_r,N|^2_P + rho sum_k ((q_k - q_ff,k)/1e4)^2 + slack costs
#   s.t. |u| <= voltage bound (hard), |I| <= current limit, |x2| <= speed limit (soft, k = 1..N),
# y_r over the horizon from the Taylor polynomial of y_r..y_r''' in the observation, the
# quantizer as an input error (the last period's Q(u) - u subtracted), the QP solved by a CasADi
# conic plugin. The same file serves every id: the limits follow the environment ("auto").
kind: mpc
plant: env                  # predict with the environment's nominal plant (dawson1994 on the RL ids,
                            #   paper on the reproduction id); a preset name or overrides also work
horizon: 12                 # periods (0.12 s at dt = 0.01): with the Riccati terminal cost the horizon only
                            #   has to see the constraints coming; 20 (reference episodes, mean / worst score):
                            #   RL-v0 100.05 / 99.78, Robust-v0 101.34 / 95.26 against 12's 100.05 / 99.78,
                            #   101.33 / 95.17, at 1.6x the QP size
weights: [1.0e4, 1.0, 1.0e-4]   # W on the (x1, x2, x3) errors (rad, rad/s, rad/s^2); with input_weight 10
                            #   the unconstrained loop (LQR) has poles near -29 +- 28j and -199 1/s
input_weight: 10.0          # rho on ((q - q_ff)/1e4)^2. 20 reference episodes (seed 0), mean / worst score,
                            #   RL-v0 | Robust-v0: 1e-3 (poles -88 +- 54j, -699): 100.05 / 99.78 | 100.98 / 95.04
                            #   (a period-2 limit cycle on some parameter draws); 3: 100.05 / 99.78 | 101.33 / 95.11;
                            #   10: 100.05 / 99.78 | 101.33 / 95.17
terminal_cost: true         # P from the discrete Riccati equation: unconstrained, the MPC is the infinite-horizon LQR
soft_penalty: [1.0e6, 1.0e6]    # linear and quadratic cost of a slack (fraction beyond a limit): large enough to be exact
                            #   (1e4 let a -Robust-v0 start trade 30 % over the current limit for tracking)
current_limit: auto         # the env's hard current limit (4.8 A on the RL ids; none on the reproduction id)
current_margin: 0.85        # x 0.85 = 4.08 A: below the monitor's soft band (from 90 %, 4.32 A); the margin
                            #   covers the quantizer and the one-period prediction error. On -Robust-v0 also
                            #   x (1 - 0.3) for the +-30 % parameters (the drive computes I with the nominal model)
speed_limit: auto           # the env's speed limit (26.7 rad/s on the RL ids)
speed_margin: 0.9
voltage_margin: 0.9         # the input bound: 90 % of the supply where the env monitors limits (21.6 V of 24 V),
                            #   out of the monitor's soft band; RL-v0 (20 reference episodes): the full supply
                            #   scores 100.03 / 99.75 against 100.05 / 99.78 (the soft-band charge exceeds the
                            #   time it saves)
quantizer_error_feedback: 1.0   # u_k = q_k - (Q(u_{k-1}) - u_{k-1}): first-order noise shaping of the quantizer
u_limit: 1.0e6              # rad/s^3 (also capped at the environment's supply)
solver: daqp                # CasADi QP plugin: daqp (dual active set, dense), qpoases, osqp or qrqp
qp_max_iter: 1000           # iteration limit; a QP needing more is a solver failure -> the safe input
screen_unconstrained: true  # a row whose unconstrained optimum meets every constraint skips the solver
dt: 0.01                    # replaced by the environment's control period (agents.experiments.rollout)
