# The verdict grid, with the plateau rule: 5 seeds of PPO (2M env steps; from scratch, residual on
# the tuned and on the paper controller) and SAC/TD3 (300k; from scratch, residual on the tuned
# controller) on QuantizedElectromechRL-v0, and PPO/SAC (from scratch, residual on the tuned
# controller) on -Robust-v0: 55 points. Any number of workers, on any number of machines, run the
# same command:
#   predef sweep --grid studies/rl_leaderboard/grids/shipped_configs.yaml --storage postgresql://USER:PW@HOST/DB
#   predef sweep --grid studies/rl_leaderboard/grids/shipped_configs.yaml --storage ... --status
# (no --storage: the study is results/rl/verdict/study.log, committed, workers on this machine only;
# an interrupted run resumes by running the same command).
# Study verdict2 (this file; results/rl/verdict2) replaces the pilot study verdict (its grid is
# studies/rl_leaderboard/grids/pilot_ppo.yaml; 5 PPO points trained under the old termination penalty of 110 and
# before the scratch/residual action units were fixed). Changes: the RL ids' end penalty
# "remaining"; from scratch, a = +-1 is the full supply (scratch.u_limit null); SAC/TD3 on 8 envs
# with 2 gradient steps per vector step (update-to-data 0.25; measured 605 env-steps/s against 290
# with 4 envs: 300k steps in about 10 min instead of 20, so the 30 off-policy points fit in about
# six hours); PPO without VecNormalize's reward normalisation (seed 0, 800k steps, the pilot
# measurement in docs/RL_RESULTS.md: best evaluation return 190 by 400k steps without it, 100
# with it and -107 with it and clip_reward 1e4: the end penalty's returns of -4000 inflate the
# running return variance that every reward is divided by); evaluations every 40k steps (PPO) / 10k (SAC, TD3); order: seed, so that a grid cut
# short (its workers stopped before the end) holds every configuration at the first seeds.
# After `predef tune` has written configs/train/tuned/, point each block's `config` at them
# ({algo: configs/train/tuned/<algo>[_residual_tuned]_<task>.yaml}); that changes the grid's hash,
# so use a new study name.
study: verdict2
out: results/rl/verdict2         # run dirs + results.csv (checkpoints/ and tb/ are git-ignored)
heartbeat: 60
order: seed                      # seed 0 of every point first, then seed 1, ...
set:
  eval.n_episodes: 5
  scratch.u_limit: null          # from scratch: a = +-1 is the env's whole supply (RL ids: 24 V)
  normalize.norm_reward: false   # PPO: VecNormalize's reward scaling hid the end penalty (below)
  eval.plateau_fraction: 0.2     # a run ends at its budget or when its best eval return is a fifth of it old
blocks:
  - group: RL-v0
    algo: [ppo]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none, tuned, paper]
    timesteps: 2000000
    seed: [0, 1, 2, 3, 4]
    set: {checkpoint_freq: 100000, eval.freq: 40000}
  - group: RL-v0
    algo: [sac, td3]
    task: [predef_env/QuantizedElectromechRL-v0]
    base: [none, tuned]
    timesteps: 300000
    seed: [0, 1, 2, 3, 4]
    set: {checkpoint_freq: 25000, eval.freq: 10000, n_envs: 8, hyperparams.gradient_steps: 2}
  - group: RL-Robust-v0
    algo: [ppo, sac]
    task: [predef_env/QuantizedElectromechRL-Robust-v0]
    base: [none, tuned]
    timesteps: {ppo: 2000000, sac: 300000}
    seed: [0, 1, 2, 3, 4]
    algo_set: {ppo: {checkpoint_freq: 100000, eval.freq: 40000},
               sac: {checkpoint_freq: 25000, eval.freq: 10000, n_envs: 8, hyperparams.gradient_steps: 2}}
