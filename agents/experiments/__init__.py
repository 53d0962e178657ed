"""Experiments on closed loops: rollouts, simulate, evaluate, Monte Carlo, compare, metrics and plots."""
