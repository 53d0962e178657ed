"""Search spaces of ``predef tune`` (rl_zoo3's ``hyperparams_opt.py`` style), its samplers and pruners.

:data:`SEARCH_SPACES` maps an algorithm to a function ``(trial, residual) -> overrides``: the
dotted train-config keys a trial sets (``hyperparams.*``, the agent section's
``hyperparams.*``, ``residual.scale`` / ``scratch.u_limit``, exploration noise).
:func:`probe_space` walks one (the first choice, the lower bound) without Optuna, so a search
space's keys are checked before any trial runs. :data:`SAMPLERS` and :data:`PRUNERS` build
Optuna's from a name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from agents.learning._storage import import_optuna

__all__ = ["SEARCH_SPACES", "SAMPLERS", "PRUNERS", "probe_space"]

_NET_ARCH = {"small": [64, 64], "medium": [256, 256]}


# Action scales (rad/s^3; the RL ids' 24 V supply is 14953): None = the whole supply.
# From scratch SAC learned at 67 % of the supply and not at 100 % in a pilot
# (results/rl/offpolicy_pilot), so the scale is a hyperparameter, not a task constant.
_SCRATCH_U_LIMITS = [None, 10_000.0, 7_500.0]
_RESIDUAL_SCALES = [4_000.0, 8_000.0, 15_000.0]


def _action_scale(trial: Any, residual: bool) -> dict[str, Any]:
    if residual:
        return {"residual.scale": trial.suggest_categorical("residual_scale", _RESIDUAL_SCALES)}
    return {"scratch.u_limit": trial.suggest_categorical("u_limit", _SCRATCH_U_LIMITS)}


def _ppo_space(trial: Any, residual: bool) -> dict[str, Any]:
    # n_steps is per env: the shipped config steps 64 envs in one batch, so the
    # rollout is n_steps x 64 samples (1024-8192) and a minibatch 256-2048 of them; rl_zoo3's
    # 256-2048 steps per env would make one rollout 16k-131k samples.
    hp = {
        "batch_size": trial.suggest_categorical("batch_size", [256, 512, 1024, 2048]),
        "n_steps": trial.suggest_categorical("n_steps", [16, 32, 64, 128]),
        "gamma": trial.suggest_categorical("gamma", [0.95, 0.98, 0.99, 0.995, 0.999]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 3e-3, log=True),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "n_epochs": trial.suggest_categorical("n_epochs", [3, 5, 10]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98, 0.99]),
        "max_grad_norm": trial.suggest_categorical("max_grad_norm", [0.3, 0.5, 1.0, 2.0]),
        "vf_coef": trial.suggest_float("vf_coef", 0.0, 1.0),
    }
    arch = _NET_ARCH[trial.suggest_categorical("net_arch", list(_NET_ARCH))]
    hp["policy_kwargs.net_arch"] = {"pi": arch, "vf": arch}
    hp["policy_kwargs.activation_fn"] = trial.suggest_categorical("activation_fn", ["tanh", "relu"])
    out = {f"hyperparams.{k}": v for k, v in hp.items()}
    std_key = "residual.log_std_init" if residual else "hyperparams.policy_kwargs.log_std_init"
    out[std_key] = trial.suggest_float("log_std_init", -4.0, 0.0)
    out.update(_action_scale(trial, residual))
    return out


def _off_policy_common(trial: Any) -> dict[str, Any]:
    # gradient steps per vector step = train_freq x k: with n_envs 8, k = 1 is an update-to-data
    # ratio of 1/8 and k = 2 of 1/4 (the grid's); rl_zoo3's k = 1 at n_envs = 1 would be 8x the
    # cost per env step.
    train_freq = trial.suggest_categorical("train_freq", [1, 2, 4, 8])
    k = trial.suggest_categorical("gradient_steps_per_step", [1, 2])
    return {
        "gamma": trial.suggest_categorical("gamma", [0.95, 0.98, 0.99, 0.995, 0.999]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-2, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 256, 512]),
        "buffer_size": trial.suggest_categorical("buffer_size", [10_000, 100_000, 1_000_000]),
        "tau": trial.suggest_categorical("tau", [0.001, 0.005, 0.01, 0.02, 0.05]),
        "train_freq": train_freq,
        "gradient_steps": train_freq * k,
        "policy_kwargs.net_arch": _NET_ARCH[trial.suggest_categorical("net_arch", list(_NET_ARCH))],
    }


def _sac_space(trial: Any, residual: bool) -> dict[str, Any]:
    hp = _off_policy_common(trial)
    # residual agents keep their small exploration (config's residual.hyperparams)
    section = "residual" if residual else "scratch"
    return {**{f"{section}.hyperparams.{k}": v for k, v in hp.items()}, **_action_scale(trial, residual)}


def _td3_space(trial: Any, residual: bool) -> dict[str, Any]:
    section = "residual" if residual else "scratch"
    out = {f"{section}.hyperparams.{k}": v for k, v in _off_policy_common(trial).items()}
    std = trial.suggest_float("noise_std", 0.0 if residual else 0.05, 0.3 if residual else 1.0)
    if residual:
        out["residual.noise_std"] = std
    else:
        out.update({"scratch.hyperparams.noise_type": "normal", "scratch.hyperparams.noise_std": std})
    out.update(_action_scale(trial, residual))
    return out


# algo -> (trial, residual) -> dotted train-config overrides
SEARCH_SPACES: dict[str, Callable[[Any, bool], dict[str, Any]]] = {
    "ppo": _ppo_space, "sac": _sac_space, "td3": _td3_space}


def _tpe(seed: int | None):
    return import_optuna().samplers.TPESampler(n_startup_trials=5, multivariate=True, seed=seed)


def _random(seed: int | None):
    return import_optuna().samplers.RandomSampler(seed=seed)


def _median(n_evaluations: int):
    return import_optuna().pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=n_evaluations // 3)


def _no_pruner(n_evaluations: int):
    return import_optuna().pruners.NopPruner()


SAMPLERS: dict[str, Callable[[int | None], Any]] = {"tpe": _tpe, "random": _random}
PRUNERS: dict[str, Callable[[int], Any]] = {"median": _median, "none": _no_pruner}


def probe_space(algo: str, residual: bool) -> dict[str, Any]:
    """The overrides of one walk through a search space (first choice, lower bound), for checks."""

    class Probe:
        def suggest_categorical(self, name, choices):
            return choices[0]

        def suggest_float(self, name, low, high, log=False):
            return low

    return SEARCH_SPACES[algo](Probe(), residual)
