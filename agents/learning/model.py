"""Stable-Baselines3 models from a train config: construction, zero-initialised residual actors.

:func:`make_model` builds the algorithm of :data:`agents.learning.config.ALGOS` with the
config's hyperparameters (``policy_kwargs.activation_fn`` by name; ``noise_type: normal``
with ``noise_std``). A residual agent's final actor layer is zeroed
(:func:`zero_init_final_layer`), so its deterministic action is exactly 0 and u = u_base;
:func:`check_zero_initial_action` measures that. torch and SB3 are imported inside the
functions, so importing this module stays cheap.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from agents.learning.config import ALGOS, TrainConfig, deep_update
from predef_env.config import ConfigError

__all__ = [
    "algo_class",
    "hyperparams",
    "make_model",
    "zero_init_final_layer",
    "check_zero_initial_action",
]


_ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU",
                "gelu": "GELU", "silu": "SiLU"}


# backend (``predef train --backend``) -> the module holding PPO, SAC, TD3 with SB3's API
BACKENDS: dict[str, str] = {"sb3": "stable_baselines3", "sbx": "sbx"}


def algo_class(algo: str, backend: str = "sb3") -> type:
    """The class of ``algo`` (a key of :data:`~agents.learning.config.ALGOS`) in ``backend``
    (:data:`BACKENDS`: ``sb3`` Stable-Baselines3, ``sbx`` its JAX port sbx-rl, the extra ``sbx``)."""
    if algo not in ALGOS:
        raise ConfigError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    try:
        module = importlib.import_module(BACKENDS[backend])
    except ImportError as exc:
        raise ConfigError(f"backend {backend!r} needs sbx-rl: pip install \"predef-env[sbx]\" "
                          f"({exc})") from exc
    return getattr(module, ALGOS[algo])


def _policy_kwargs(pk: Mapping[str, Any] | None, backend: str = "sb3") -> dict[str, Any]:
    pk = dict(pk or {})
    act = pk.get("activation_fn")
    if isinstance(act, str) and backend == "sbx":  # flax.linen functions: nn.tanh, nn.relu, ...
        import flax.linen as fnn

        if not hasattr(fnn, act.lower()):
            raise ConfigError(f"unknown activation_fn {act!r} for backend sbx")
        pk["activation_fn"] = getattr(fnn, act.lower())
        return pk
    import torch.nn as nn

    if isinstance(act, str):
        name = _ACTIVATIONS.get(act.lower(), act)
        if not hasattr(nn, name):
            raise ConfigError(f"unknown activation_fn {act!r}; use one of {sorted(_ACTIVATIONS)}")
        pk["activation_fn"] = getattr(nn, name)
    return pk


def hyperparams(cfg: TrainConfig, residual: bool) -> dict[str, Any]:
    """The algorithm's keyword arguments for the residual (or from-scratch) agent: the
    config's ``hyperparams`` with the agent section's on top (a copy; PPO residual agents get
    ``policy_kwargs.log_std_init`` from ``residual.log_std_init``)."""
    hp = deep_update(dict(cfg.hyperparams), cfg.agent(residual).hyperparams)
    if residual and cfg.algo == "ppo" and cfg.residual.log_std_init is not None:
        hp.setdefault("policy_kwargs", {})["log_std_init"] = cfg.residual.log_std_init
    return hp


# set by train() itself, not by hyperparams; read by make_model, not by the SB3 class
_SET_BY_TRAIN = frozenset({"self", "env", "seed", "tensorboard_log", "verbose", "device",
                           "_init_setup_model"})
_MAKE_MODEL_KEYS = frozenset({"noise_type", "noise_std"})
_POSITIVE_INTS = ("n_steps", "batch_size", "n_epochs", "buffer_size")
_UNIT_INTERVAL = ("gamma", "tau", "gae_lambda")


def check_hyperparams(cfg: TrainConfig, residual: bool, backend: str = "sb3") -> None:
    """Check the hyperparameters of a train config before anything is built.

    Every key must be an argument of the algorithm's class (or ``noise_type``/``noise_std``);
    numbers are checked where their range is known (``learning_rate`` > 0, ``gamma``, ``tau``,
    ``gae_lambda`` in (0, 1], ``n_steps``, ``batch_size``, ``n_epochs``, ``buffer_size``
    integers >= 1, ``learning_starts`` >= 0). A ConfigError names the key.
    """
    import inspect

    from predef_env.config import check_int, check_positive

    hp = hyperparams(cfg, residual)
    cls = algo_class(cfg.algo, backend)
    allowed = (set(inspect.signature(cls.__init__).parameters) - _SET_BY_TRAIN) | _MAKE_MODEL_KEYS
    unknown = sorted(set(hp) - allowed)
    if unknown:
        raise ConfigError(f"unknown hyperparameter(s) {unknown} for {ALGOS[cfg.algo]} "
                          f"(its arguments: {sorted(allowed - {'policy'})})")
    where = "hyperparams."
    lr = hp.get("learning_rate")
    if lr is not None and not callable(lr) and not isinstance(lr, str):
        check_positive(where + "learning_rate", lr)
    for key in _UNIT_INTERVAL:
        if key in hp and not check_positive(where + key, hp[key]) <= 1.0:
            raise ConfigError(f"{where}{key} must lie in (0, 1], got {hp[key]!r}")
    for key in _POSITIVE_INTS:
        if key in hp:
            check_int(where + key, hp[key], 1)
    if "learning_starts" in hp:
        check_int(where + "learning_starts", hp["learning_starts"], 0)


def make_model(cfg: TrainConfig, residual: bool, venv: Any, seed: int = 0,
               tb_dir: str | None = None, verbose: int = 0, backend: str = "sb3"):
    """The SB3 (or sbx) model of a train config on ``venv``; residual agents
    zero-initialised (sb3 only: the zero final layer is set on the torch modules)."""
    from stable_baselines3.common.noise import NormalActionNoise

    algo = cfg.algo
    hp = hyperparams(cfg, residual)
    policy = hp.pop("policy", "MlpPolicy")
    if residual and backend != "sb3":
        raise ConfigError(f"--residual needs backend sb3 (the zero-initialised actor is set on "
                          f"torch modules), got backend {backend!r}")
    hp["policy_kwargs"] = _policy_kwargs(hp.get("policy_kwargs"), backend)
    noise_type = hp.pop("noise_type", None)
    noise_std = hp.pop("noise_std", None)
    if residual and cfg.residual.noise_std is not None and algo == "td3":
        noise_type, noise_std = "normal", cfg.residual.noise_std
    if noise_type is not None:
        if noise_type != "normal":
            raise ConfigError(f"noise_type must be 'normal', got {noise_type!r}")
        n = venv.action_space.shape[0]
        hp["action_noise"] = NormalActionNoise(np.zeros(n), float(noise_std) * np.ones(n))
    cls = algo_class(algo, backend)
    device = {"device": "cpu"} if backend == "sb3" else {}
    model = cls(policy, venv, seed=seed, tensorboard_log=tb_dir, verbose=verbose, **device, **hp)
    if residual and cfg.residual.zero_init:
        zero_init_final_layer(model, cfg.residual.log_std_init)
    return model


def _final_actor_layers(model: Any) -> list[Any]:
    """The Linear layers whose output is the actor's mean action (before any squashing)."""
    import torch.nn as nn

    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO / A2C
        return [policy.action_net]
    actor = policy.actor
    if isinstance(actor.mu, nn.Linear):  # SAC
        return [actor.mu]
    linears = [m for m in actor.mu if isinstance(m, nn.Linear)]  # TD3: Linear .. Linear, Tanh
    return [linears[-1]]


def zero_init_final_layer(model: Any, log_std_init: float | None = None) -> None:
    """Zero the weights and bias of the actor's final layer: the mean action is exactly 0.

    SAC: also the log-std head (weight 0, bias ``log_std_init``), so the initial exploration
    std is exp(log_std_init) everywhere. TD3: the target actor is synchronised. PPO's
    log-std is set through ``policy_kwargs["log_std_init"]`` at construction.
    """
    import torch

    with torch.no_grad():
        for layer in _final_actor_layers(model):
            layer.weight.zero_()
            layer.bias.zero_()
        actor = getattr(model.policy, "actor", None)
        if actor is not None and hasattr(actor, "log_std") and log_std_init is not None:
            if isinstance(actor.log_std, torch.nn.Linear):
                actor.log_std.weight.zero_()
                actor.log_std.bias.fill_(float(log_std_init))
        target = getattr(model.policy, "actor_target", None)
        if target is not None:
            target.load_state_dict(model.policy.actor.state_dict())


def check_zero_initial_action(model: Any, n: int = 256, seed: int = 0) -> float:
    """Largest |deterministic action| of ``model`` on ``n`` random observations (want 0.0).

    Observations are drawn N(0, 3^2) per entry (the scale after VecNormalize, clipped at
    +-10), which covers far more than the initial data.
    """
    rng = np.random.default_rng(seed)
    shape = model.observation_space.shape
    obs = np.clip(rng.normal(0.0, 3.0, (n, *shape)), -10, 10).astype(np.float32)
    action, _ = model.predict(obs, deterministic=True)
    return float(np.max(np.abs(action)))
