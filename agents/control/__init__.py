"""Controllers behind the Policy contract: the paper's predefined-time backstepping and the baselines."""
