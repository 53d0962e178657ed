# Run config of the registered task predef_env/QuantizedElectromech-v0 (its settings: predef_env/tasks.py, predef_env/__init__.py),
# with the paper's controller as the analytic/residual base. Used by predef tune --env and predef sweep (task).
description: "predef_env/QuantizedElectromech-v0, paper controller"
env_id: predef_env/QuantizedElectromech-v0
env: {}
controller: ../controller/paper.yaml
x0: [0.1, 0.1, 0.1]            # the paper's start (the id has no x0_range)
seed: 0
band: 0.05
