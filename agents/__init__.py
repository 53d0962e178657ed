"""Controllers and tools for the quantized electromechanical benchmark.

Packages: :mod:`agents.control` (the paper's controller and the baselines),
:mod:`agents.learning` (residual wrappers, Stable-Baselines3 training, trained policies),
:mod:`agents.experiments` (rollouts, simulate, evaluate, Monte Carlo, compare, metrics,
plots). On top: :mod:`agents.policy` (the Policy contract and the policy-spec resolver) and
:mod:`agents.cli` (the ``predef`` command).

A trained model on the env id it was trained for::

    import gymnasium as gym
    from agents import load_policy

    policy = load_policy("best:QuantizedElectromechRL-v0")  # or a run dir, rl_zoo3 folder, zip
    env = gym.make(policy.env_id, **policy.env_kwargs)
"""

from agents.control.backstepping import BacksteppingConfig, PredefinedTimeBackstepping
from agents.learning.residual import ResidualActionWrapper
from agents.policy import Policy, load_policy

__all__ = ["BacksteppingConfig", "PredefinedTimeBackstepping", "Policy", "ResidualActionWrapper",
           "load_policy"]
