# The precision target (worst max|e| after T_j <= 0.01 rad on 1000 Monte Carlo starts): the
# precision grid's residual on the paper controller settles all 1000 starts, but each seed holds
# a periodic error after T_j whose peak is the same from every start (0.024-0.047 rad for the
# best models): the band bonus within 0.01 rad pays for the time inside the band, little for the
# peaks outside it, and the e^2 term of RL-v0's reward costs 4e-4 per step at 0.02 rad. Here the
# tracking term is 100 min(e^2, (0.1 rad)^2), the same 1 per step as RL-v0's for |e| >= 0.1 rad
# but 100 times steeper below (0.04 per step at 0.02 rad, 0.01 at 0.01 rad), and the band bonus
# is paid within 0.005 rad; the worst step cost, and so the end penalty, stays 1.11. Evaluation
# on RL-v0's own reward (eval_env_overrides.reward), as in the precision grid. 5 seeds, 2M env
# steps, the verdict grid's evaluation and plateau rule. Rows "ppo_res (precision_tight)".
#   bash studies/rl_precision/run.sh steep_reward   (one per core)
study: precision_tight
out: results/rl/precision_tight
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  checkpoint_freq: 100000
  eval.freq: 40000
  env_overrides.reward: {tracking_weight: 100.0, error_clip: 0.1, effort_weight: 0.01,
                         effort_scale: 14953.296631697473, band: 0.005, band_bonus: 0.1,
                         divergence_penalty: remaining}
  eval_env_overrides.reward: {tracking_weight: 1.0, error_clip: 1.0, effort_weight: 0.01,
                              effort_scale: 14953.296631697473, band: 0.05, band_bonus: 0.1,
                              divergence_penalty: remaining}
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [paper]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
