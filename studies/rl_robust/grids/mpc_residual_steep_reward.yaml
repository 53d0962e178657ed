# Can a learned correction beat the MPC, the best analytic controller on Robust-v0? The Robust-v0
# target's best run, a PPO residual on the oracle (oracle_residual_steep_reward.yaml), scores
# IQM 101.71 against the MPC's 101.76 (P(run > MPC) 0.05). Here the same residual, reward and
# budget on the MPC itself (configs/controller/mpc.yaml: the drive's limits as constraints, the
# nominal model): the base already uses the current the oracle's drive leaves, so what is left to
# learn is the model error of the +-30 % parameters. 3 seeds (the MPC base costs ~0.2 ms per
# row-step in training and in each model's 1,000-start Monte Carlo), 2M env steps, plateau rule.
# Rows "ppo_res_mpc (robust_mpc_residual_steep_reward)". Result (23 Dec 2026): a tie; the plateau
# rule stopped the seeds at 440k-1.04M steps, seed 1's best model is above the MPC on 15 of 20
# paired episodes by a median +0.003 score points (P(run > MPC) 0.75 [0.55, 0.95]; seed 2 ends one
# episode at a limit): results/rl/robust_mpc_residual_steep_reward/paired.md.
#   bash studies/rl_robust/run.sh mpc_residual_steep_reward   (one per core)
study: robust_mpc_residual_steep_reward
out: results/rl/robust_mpc_residual_steep_reward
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
  - group: RL-Robust-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [configs/controller/mpc.yaml]
    timesteps: 2000000
    seed: [0, 1, 2]
