# What stops a SAC residual on the paper controller from spinning the link away (docs/RL_RESULTS.md,
# the first comparison: seeds whose final models had IAE 270-926 rad s on the nominal dawson1994
# run config at 8k steps). One block per variant, 5 seeds each, the first comparison's budget
# (8000 env steps, an evaluation every 2000):
#   base        configs/train/sac.yaml as shipped (nominal plant, u_max 1e6 rad/s^3)
#   v24         the 24 V supply (configs/train/dawson1994_v24.yaml): the env clips u
#   v24_clip    the same with residual.clip_base: the base is clipped to the supply before the
#               residual is added, so a = -1 always takes `scale` off the applied input
#   lr_1e-4     learning rate 1e-4 (actor, critics and entropy coefficient; SB3 has one)
#   scale_2000  residual.scale 2000 rad/s^3 instead of 8000
#   base_obs    u_base appended to the observation (include_base_action_in_obs)
#   predef sweep --grid studies/rl_residual_stability/grid.yaml
#   python studies/rl_residual_stability/summarise.py        # evaluates each run, writes summary.md
study: residual_ablation
out: results/rl/residual_ablation
heartbeat: 60
order: seed
set:
  eval.freq: 2000
blocks:
  - &paper
    group: base
    algo: [sac]
    task: [configs/dawson1994.yaml]
    base: [paper]
    timesteps: 8000
    seed: [0, 1, 2, 3, 4]
  - <<: *paper
    group: v24
    task: [configs/train/dawson1994_v24.yaml]
  - <<: *paper
    group: v24_clip
    task: [configs/train/dawson1994_v24.yaml]
    set: {residual.clip_base: true}
  - <<: *paper
    group: lr_1e-4
    set: {hyperparams.learning_rate: 1.0e-4}
  - <<: *paper
    group: scale_2000
    set: {residual.scale: 2000.0}
  - <<: *paper
    group: base_obs
    set: {residual.include_base_action_in_obs: true}
