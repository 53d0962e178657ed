# Run: the prescribed-time controller on the RL task predef_env/QuantizedElectromechRL-v0
# (24 V supply, episodes end beyond 4.8 A or 26.7 rad/s); its current clamp is on there.
# predef sweep-tj --config configs/prescribed_time_rl.yaml --tj 1 2 5 10 20 --n 1000 --min-time --out runs/pt_tj_rl
description: "RL task id QuantizedElectromechRL-v0, prescribed-time controller"
env_id: predef_env/QuantizedElectromechRL-v0
env: {}
controller: controller/prescribed_time_rl.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
