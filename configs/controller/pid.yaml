# Engineering baseline: cascaded discrete PID with y_r' and gravity feed-forward, clamping
# anti-windup (agents.control.pid.CascadedPID). Per control period dt:
#   v_ref = y_r' + PID_position(y_r - x1)            |v_ref| <= position.limit  (rad/s)
#   a_ref = (N/M) sin x1 + PID_velocity(v_ref - x2)  |a_ref| <= velocity.limit  (rad/s^2, x3 = I/M)
#   u     = PID_current(a_ref - x3)                  |u|     <= current.limit   (rad/s^3)
# (N/M) from the NOMINAL plant named below, not from the simulated one.
#
# TUNED FOR dawson1994 AT dt = 0.01 s (quantizer rho = 0.96, u_min = 0.99, y_r = sin t):
# 1. Current loop by discrete pole placement on the zero-order-hold model
#      x3_{k+1} = a0 x3_k + b0 u_k,  a0 = exp(-c_R dt) = 0.1353,  b0 = (1 - a0)/c_R = 4.323e-3
#    (c_R = R/L = 200 1/s; back-emf treated as a disturbance), backward-Euler PI, double closed-loop
#    pole z = exp(-150 dt) = 0.223:  kp = (a0 - z^2)/b0 = 19.8,  ki = ((1 + a0 - 2 z)/b0 - kp)/dt = 13960.
#    (Deadbeat, z = 0, tracks slightly better, 1.2e-4 vs 2.0e-4 rad, but leaves less margin.)
# 2. Velocity and position loops by a grid search of closed-loop simulations (dawson1994, dt 0.01,
#    quantizer on, x0 = (0.1, 0.1, 0.1), 20 s), minimising max |e| over t in [5, 20] s subject to
#    (i) gain margin 2 (6 dB) both ways per loop: the linearised sampled cascade
#        (CascadedPID.linearized_poles) stays stable with each loop's (kp, ki) scaled by 2 and by 1/2,
#    (ii) peak |u| <= 2e4 rad/s^3.
#    Grid: kp_pos in {4, 6, 10, 15}, ki_pos/kp_pos in {0.5, 1, 2}; kp_vel in {30, 50, 80, 120},
#    ki_vel/kp_vel in {5, 10, 20}. Best: kp_pos 10, ki_pos 20, kp_vel 80, ki_vel 800 ->
#    max |e| = 2.0e-4 rad, peak |u| = 6.1e3, largest closed-loop |z| = 0.973 (the slow PI zero).
# Not robust to the printed "paper" preset: there c_R = 13 1/s and these current-loop gains make the
# linearised loop unstable (|z| = 1.26) even with the paper's N/M in the feed-forward.
kind: pid
plant: dawson1994            # nominal plant of the gravity feed-forward (preset, mapping of overrides, or env)
position: {kp: 10.0, ki: 20.0, kd: 0.0, limit: 20.0}      # ki 1/s^2 ... -> v_ref (rad/s)
velocity: {kp: 80.0, ki: 800.0, kd: 0.0, limit: 500.0}    # -> x3 reference (rad/s^2)
current: {kp: 19.8, ki: 13960.0, kd: 0.0, limit: 5.0e4}   # -> u (rad/s^3); 5e4 is v0 = 80 V on dawson1994
velocity_feedforward: true
gravity_feedforward: true
dt: 0.01                     # replaced by the environment's control period (agents.experiments.rollout); the gains assume 0.01
