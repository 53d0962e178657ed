# Classical adaptive neural backstepping: the infinite-time design the paper improves on
# (agents.control.classical.ClassicalBackstepping). The paper's controller (configs/controller/paper.yaml)
# with its predefined-time terms replaced by linear ones:
#   zeta_s  = Gamma_s + k_s chi_s            (instead of the sig^(1+2p), sig^(1-2p) terms; no epsilon switch)
#   eta^_s' = lambda_s chi_s^2/(2 a_s^2) Phi_s^T Phi_s - sigma_s eta^_s   (Remark 6, no eta^^(1+2p) term)
# chi_s, nu_s, u (with 1/(1 - kappa)), the RBF networks and the eta^ update are the paper's.
# Loaded via agents.run_config.make_controller -> agents.control.build_controller; unknown keys are an error.
kind: classical
m: 3
k: [2.39, 2.39, 2.39]       # linear gains (1/s): tau1/2^(1+p) + tau2/2^(1-p) = 1.215 + 1.175, i.e. the paper's
                            #   two power terms evaluated at |chi_s| = 1 (p = 0.07, T_j = 20 s)
sigma: [2.244, 2.244, 2.244] # sigma-modification (1/s): the paper's linear decay rate tau2 = pi/(p T_j)
# Shared with the paper's controller (Section 4 values, see configs/controller/paper.yaml):
a: [1.0, 2.0, 2.0]
d: [0.001, 0.01, 0.01]
lambda: [1.0, 0.07, 0.01]
eta_hat0: [4.0, 2.0, 3.0]
rho: 0.96                   # replaced by the environment's quantizer density (agents.experiments.rollout)
rbf: {n_centres: 6, low: -2.0, high: 2.0, width: 2.0}
dt: 0.01                    # replaced by the environment's control period (agents.experiments.rollout)
x1_includes_eta: false
eta_scheme: semi_implicit   # eta_{k+1} = (eta_k + dt growth_k) / (1 + dt sigma): implicit decay, eta^ >= 0
