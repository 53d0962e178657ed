# The verdict grid, with the plateau rule: 5 seeds of PPO (2M env steps; from scratch, residual on
# the tuned and on the paper controller) and SAC/TD3 (300k; from scratch, residual on the tuned
# controller) on QuantizedElectromechRL-v0, and PPO/SAC (from scratch, residual on the tuned
# controller) on -Robust-v0: 55 points. Any number of workers, on any number of machines, run the
# same command:
#   predef sweep --grid studies/rl_leaderboard/grids/shipped_configs.yaml --storage postgresql://USER:PW@HOST/DB
#   predef sweep --grid studies/rl_leaderboard/grids/shipped_configs.yaml --storage ... --status
# (no --storage: the study is results/rl/verdict/study.log, committed, workers on this machine only;
# an interrupted run resumes by running the same command).
# After `predef tune` has written configs/train/tuned/, point each block's `config` at them
# ({algo: configs/train/tuned/<algo>[_residual_tuned]_<task>.yaml}); that changes the grid's hash,
# so use a new study name.
study: verdict
out: results/rl/verdict          # run dirs + results.csv (checkpoints/ and tb/ are git-ignored)
heartbeat: 60
set:
  eval.freq: 20000               # env steps between EvalCallback evaluations (learning curve)
  eval.n_episodes: 5
  eval.plateau_fraction: 0.2     # a run ends at its budget or when its best eval return is a fifth of it old
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none, tuned, paper]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    set: {checkpoint_freq: 100000}
  - group: RL-v0
    algo: [sac, td3]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none, tuned]
    timesteps: 300000
    seed: [0, 1, 2, 3, 4]
    set: {checkpoint_freq: 25000}
  - group: RL-Robust-v0
    algo: [ppo, sac]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none, tuned]
    timesteps: {ppo: 2000000, sac: 300000}
    seed: [0, 1, 2, 3, 4]
    algo_set: {ppo: {checkpoint_freq: 100000}, sac: {checkpoint_freq: 25000}}
