# Policy spec for `predef compare`: the feedback-linearisation oracle of
# configs/controller/oracle.yaml with the model of the simulated environment's plant (plant: env),
# as oracle.yaml advises for the paper preset. Poles unchanged.
controller: ../../configs/controller/oracle.yaml
controller_overrides: {plant: env}
