# Run: the robust RL task (+-30 % parameters, noise, load disturbance, switched references) predef_env/QuantizedElectromechRL-Robust-v0 (settings in predef_env/tasks.py:
# dawson1994 plant, action = armature voltage / 24 V, scaled observation, constraint monitor
# terminating beyond 4.8 A or 26.7 rad/s). Analytic controllers act through
# agents.control.task_adapter.TaskAdapter; predef evaluate reports the normalized score.
# predef evaluate --config configs/rl_robust.yaml --policy configs/controller/oracle.yaml --out runs/rl_robust_oracle
# predef compare --config configs/rl_robust.yaml --policies zero analytic configs/controller/oracle.yaml --out runs/rl_robust_compare
description: "RL task id QuantizedElectromechRL-Robust-v0 (paper controller by default)"
env_id: predef_env/QuantizedElectromechRL-Robust-v0
env: {}
controller: controller/paper.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
