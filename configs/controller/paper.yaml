# Adaptive predefined-time neural controller of Zhang & Yu, Actuators 2024, 13(9), 366.
# Design values of Section 4 (Simulation Example), paragraph "We choose the design parameters
# as ..." unless marked otherwise; equation numbers are the paper's (see NOTES.md). The text
# extract has no page numbers, so sources are given by section, paragraph and equation.
# Loaded by agents.control.backstepping.BacksteppingConfig.from_yaml; unknown keys are an error.

m: 3                      # Section 4: "m = 3" (x1 = q, x2 = q', x3 = I/M)
p: 0.07                   # Section 4: "p = 0.07"; Lemma 1 requires 0 < p < 0.5
predefined_time: 20.0     # Section 4: "in a given time T_j = 20 s" (s)
a: [1.0, 2.0, 2.0]        # Section 4: a1 = 1, a2 = 2, a3 = 2  (Gamma_s, eq. (24)/(40)/(52))
d: [0.001, 0.01, 0.01]    # Section 4: d1 = 0.001, d2 = 0.01, d3 = 0.01  (eqs. (23), (39), (51))
lambda: [1.0, 0.07, 0.01] # Section 4: lambda1 = 1, lambda2 = 0.07, lambda3 = 0.01  (eqs. (25), (41), (54))
eta_hat0: [4.0, 2.0, 3.0] # Section 4: initial conditions [.., eta^1(0), eta^2(0), eta^3(0)] = [.., 4, 2, 3]
rho: 0.96                 # Section 4: "rho = 0.96" -> kappa = (1 - rho)/(1 + rho) in (51); null = no quantizer

rbf:                      # Section 4: "each input variable selects six nodes ... The width of the
  n_centres: 6            #   basis functions is selected as 2 ... centers distributed evenly in
  low: -2.0               #   [-2, 2]^3 / [-2, 2]^7 / [-2, 2]^10"  (eq. (15), full tensor grid)
  high: 2.0
  width: 2.0

dt: 0.01                  # Section 4: "with a sampling time of 0.01 s"; read here as the control
                          #   period (zero-order hold of u, one eta^ update per period) - the paper
                          #   does not say whether it is also only the logging step

reference:                # Section 4: "make y follow y_r = sin(t)"
  kind: sine
  amplitude: 1.0
  omega: 1.0
  phase: 0.0
  offset: 0.0

# --- OUR CHOICES: the paper leaves these open ------------------------------------------------
epsilon: 0.001            # OUR CHOICE. The paper never gives the accuracy epsilon of (24)/(40).
                          #   1e-3 rad is 1/1000 of the reference amplitude and well inside any
                          #   tracking band worth reporting (Theorem 1: |chi_1| <= sqrt(2 p T_j
                          #   Delta / pi) = 0.94 sqrt(Delta) here), so the switch does not limit
                          #   accuracy. At |chi| = 1e-3 the power terms it removes add only
                          #   ~3.6e-3 to zeta (chi*zeta ~ 4e-6 << d_s), so the jump is harmless,
                          #   and sig^(1-2p) is off only in a tiny band around chi = 0, where
                          #   Remark 5 wants it off (its derivative is singular there).
zeta_m_switch: true       # OUR CHOICE. (52) prints only the |chi_m| >= epsilon branch of zeta_m;
                          #   we apply the same switch as (24)/(40) (false = literal print).
x1_includes_eta: false    # As printed: X_1 = [x1, y_r, y_r'] (no eta^1), Section 3, step 1.
eta_scheme: semi_implicit # OUR CHOICE. The integration of (25)/(41)/(54) is not stated; the
                          #   semi-implicit step (decay implicit, frozen coefficient) is first-order
                          #   consistent and keeps eta^ >= 0 like the ODE (Lemma 3); "euler" is
                          #   explicit Euler clipped at 0.
