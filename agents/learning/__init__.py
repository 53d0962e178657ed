"""Learning on the environment: residual-action wrappers, Stable-Baselines3 training, trained policies."""
