# The training grid of docs/RL_RESULTS.md (63 runs, formerly the process pool of
# studies/rl_baselines/summarise.py): PPO/SAC/TD3 from scratch and residual on the paper controller,
# 3 seeds, on the nominal dawson1994 run config and under |v0| <= 24 V; residual on the tuned
# controller (residual.scale 1000 rad/s^3); the nominal rows again at the longer budget.
# Run directories runs/rl/<condition>/<agent>_s<seed>, as studies/rl_baselines/summarise.py reads them.
#   predef sweep --grid studies/rl_baselines/grid.yaml            # any number of workers
#   python studies/rl_baselines/summarise.py evaluate && python studies/rl_baselines/summarise.py report
study: rl_experiments
out: runs/rl
heartbeat: 60
blocks:
  - &short
    group: nominal
    algo: [sac, td3, ppo]
    task: [configs/dawson1994.yaml]
    base: [none, paper]
    timesteps: {ppo: 30000, sac: 8000, td3: 8000}
    seed: [0, 1, 2]
    algo_set: {ppo: {eval.freq: 10000}, sac: {eval.freq: 2000}, td3: {eval.freq: 2000}}
  - <<: *short
    group: v24
    task: [configs/train/dawson1994_v24.yaml]
  - <<: *short
    group: nominal
    base: [tuned]
    base_set: {tuned: {residual.scale: 1000.0}}
  - <<: *short
    group: nominal_long
    timesteps: {ppo: 100000, sac: 20000, td3: 20000}
    algo_set: {ppo: {eval.freq: 10000}, sac: {eval.freq: 2500}, td3: {eval.freq: 2500}}
