# Policy spec for `predef compare`: the cascaded PID of configs/controller/pid.yaml with its
# gravity feed-forward model taken from the simulated environment's plant (plant: env), so the
# same file serves the paper preset (whose N/M differs from dawson1994's). Gains unchanged.
controller: ../../configs/controller/pid.yaml
controller_overrides: {plant: env}
