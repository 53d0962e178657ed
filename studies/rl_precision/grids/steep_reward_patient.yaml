# The precision target: precision_tight with a patient plateau rule. There the rule (no better
# evaluation for a fifth of the 2M budget) stopped seeds 2 and 4 at 480k env steps, flat at the
# bottom (best evaluation returns -1393, -1479) before they had started to learn, while seeds 0, 1
# and 3 ran to 2M and met the precision target. Here eval.plateau_min_steps: 1000000 holds the stop
# back for the first half of the budget; everything else is precision_tight's (its comment says why the
# reward). Seeds 2 and 4 first (precision_tight's seeds 0, 1, 3 never met the rule before 1M, so
# they would rerun bit for bit), then five new seeds 5-9: how often a seed learns at all.
# Rows "ppo_res (precision_tight_patient)".
#   bash studies/rl_precision/run.sh steep_reward_patient   (one per core)
study: precision_tight_patient
out: results/rl/precision_tight_patient
heartbeat: 60
order: seed
set:
  eval.n_episodes: 5
  normalize.norm_reward: false
  eval.plateau_fraction: 0.2
  eval.plateau_min_steps: 1000000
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
    seed: [2, 4, 5, 6, 7, 8, 9]
