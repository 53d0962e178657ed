"""Stable-Baselines3 trainers (PPO, SAC, TD3), pure and residual, and loading them back.

``predef train --algo {ppo,sac,td3} [--residual] [--config configs/train/ALGO.yaml]
--timesteps N --seed S --out DIR`` calls :func:`train`; the evaluation harness loads a run
directory with :func:`load_policy_dir`, which returns a :class:`~agents.policy.Policy` on
*raw* observations.

The training stack (one environment; ``n_envs`` copies in a ``DummyVecEnv``)::

    QuantizedElectromechEnv(run config env + env_overrides)      raw obs, u in rad/s^3
      -> ResidualActionWrapper(base, scale)   [--residual]       a in [-1, 1]: u = u_base + scale a
         or make_rescaled_env(u_limit)        [from scratch]     a in [-1, 1]: u = u_limit a
      -> SelectObservation(drop obs_exclude)                     default drops t / T_j
      -> Monitor -> DummyVecEnv -> VecNormalize(obs, reward as configured)

Episode length: training episodes default to ``t_final`` = 25 s (2 500 steps at dt = 0.01 s),
5 s past T_j = 20 s, to get more episodes (more initial transients, the hard part) per
step; the EvalCallback and every reported number use the run config's full 40 s. So that
the shorter episodes do not leave part of the time axis unseen, the network does not get
the t / T_j entry (``obs_exclude``): the policy is time-invariant, and time-limit
truncation is bootstrapped by SB3 (``TimeLimit.truncated``), i.e. treated as an
infinite-horizon task. The residual base controller keeps its own clock (it never reads t).

Residual agents start *at* the analytic controller: the final actor layer is zero, so the
deterministic action is exactly 0 and u = u_base (:func:`check_zero_initial_action`);
exploration noise starts small (PPO ``log_std_init``, SAC log-std bias, TD3 action noise);
``warmup_steps`` holds the actor fixed while the critic learns (:class:`ActorFreezeCallback`).
Off-policy residual agents use a small ``learning_starts``: SB3 fills it with *uniform*
random actions, i.e. +-scale residuals.

Files in the run directory: ``model.zip`` + ``vecnormalize.pkl`` (final), ``best_model.zip``
+ ``vecnormalize_best.pkl`` (best EvalCallback mean return), ``checkpoints/``,
``evaluations.npz`` (EvalCallback log), ``monitor/`` (training episodes), ``tb/``
(TensorBoard), ``resolved_config.yaml`` (everything needed to rebuild env, wrappers and base
controller) and ``train_summary.json`` (timesteps, wall-clock, steps/s).

Heavy imports (torch, SB3) happen inside functions so that ``predef --help`` stays fast.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import pickle
import platform
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.cli import command
from agents.paths import CONFIG_DIR, PROJECT_ROOT
from predef_env.config import ConfigError, dump_yaml, load_yaml, reject_unknown

__all__ = [
    "ALGOS",
    "load_train_config",
    "train",
    "load_policy_dir",
    "LearnedPolicy",
    "SelectObservation",
    "FixedSeedCycle",
    "eval_env_settings",
    "make_model",
    "zero_init_final_layer",
    "check_zero_initial_action",
    "build_env",
]

ALGOS = ("ppo", "sac", "td3")
DEFAULT_TRAIN_DIR = CONFIG_DIR / "train"
DEFAULT_RUN_CONFIG = CONFIG_DIR / "dawson1994.yaml"

_TOP_KEYS = ("algo", "description", "run_config", "controller", "n_timesteps", "n_envs",
             "env_overrides", "eval_env_overrides", "obs_exclude", "normalize", "scratch",
             "residual", "hyperparams", "eval", "checkpoint_freq", "torch_threads")
_NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward")
_SCRATCH_KEYS = ("u_limit", "hyperparams")
_RESIDUAL_KEYS = ("scale", "include_base_action_in_obs", "base_obs_scale", "zero_init",
                  "log_std_init", "noise_std", "warmup_steps", "hyperparams")
_EVAL_KEYS = ("freq", "n_episodes", "seeds")
_ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU",
                "gelu": "GELU", "silu": "SiLU"}


# --- config --------------------------------------------------------------------------------
def _deep_update(base: dict[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in new.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _deep_update(dict(out[key]), value)
        else:
            out[key] = copy.deepcopy(value)
    return out


_FLOAT_RE = None


def _numbers(value: Any) -> Any:
    """Turn numeric strings into floats, recursively (YAML 1.1 reads ``1e-3`` as a string)."""
    global _FLOAT_RE
    if _FLOAT_RE is None:
        import re

        _FLOAT_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
    if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
        return float(value)
    if isinstance(value, Mapping):
        return {k: _numbers(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_numbers(v) for v in value]
    return value


def _set_dotted(cfg: dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    node = cfg
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise ConfigError(f"cannot set {dotted!r}: {key!r} is not a mapping")
    node[keys[-1]] = value


def load_train_config(algo: str, config_path: str | Path | None = None,
                      overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Read ``configs/train/ALGO.yaml`` (or ``config_path``), check keys, apply overrides.

    ``overrides`` maps dotted keys (``"hyperparams.learning_rate"``, ``"residual.scale"``) to
    values. ``run_config`` and ``controller`` are resolved relative to the YAML's folder.
    """
    if algo not in ALGOS:
        raise ConfigError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    path = Path(config_path) if config_path is not None else DEFAULT_TRAIN_DIR / f"{algo}.yaml"
    cfg = load_yaml(path)
    for dotted, value in (overrides or {}).items():
        _set_dotted(cfg, dotted, value)
    cfg = _numbers(cfg)
    reject_unknown(f"train config {path}", cfg, _TOP_KEYS)
    if cfg.setdefault("algo", algo) != algo:
        raise ConfigError(f"{path} is for algo {cfg['algo']!r}, not {algo!r}")
    for key, allowed in (("normalize", _NORMALIZE_KEYS), ("scratch", _SCRATCH_KEYS),
                         ("residual", _RESIDUAL_KEYS), ("eval", _EVAL_KEYS)):
        cfg[key] = dict(cfg.get(key) or {})
        reject_unknown(f"train config {path}: {key}", cfg[key], allowed)
    base_dir = path.resolve().parent
    run_config = cfg.get("run_config") or DEFAULT_RUN_CONFIG
    cfg["run_config"] = str(_resolve(run_config, base_dir))
    if cfg.get("controller") is not None and isinstance(cfg["controller"], str):
        cfg["controller"] = str(_resolve(cfg["controller"], base_dir))
    cfg.setdefault("n_envs", 1)
    cfg.setdefault("env_overrides", {})
    cfg.setdefault("eval_env_overrides", {})
    cfg.setdefault("obs_exclude", ["t_over_T"])
    cfg.setdefault("hyperparams", {})
    cfg.setdefault("checkpoint_freq", 25_000)
    cfg.setdefault("torch_threads", 1)
    cfg["config_path"] = str(path.resolve())
    return cfg


def _resolve(p: str | Path, base_dir: Path) -> Path:
    p = Path(p)
    if p.is_absolute():
        return p
    for root in (base_dir, PROJECT_ROOT, Path.cwd()):
        if (root / p).exists():
            return (root / p).resolve()
    return (base_dir / p).resolve()


# --- environment -----------------------------------------------------------------------------
class SelectObservation(gym.ObservationWrapper):
    """Keep the observation entries ``keep`` (indices into a Box observation), in order."""

    def __init__(self, env: gym.Env, keep: Sequence[int]):
        super().__init__(env)
        self.keep = np.asarray(keep, dtype=np.int64)
        space = env.observation_space
        self.observation_space = spaces.Box(space.low[self.keep], space.high[self.keep],
                                            dtype=space.dtype)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation)[self.keep]


class FixedSeedCycle(gym.Wrapper):
    """Every ``reset()`` without a seed uses the next seed of ``seeds`` (cyclically).

    Gives the EvalCallback the same held-out episodes at every evaluation, so its learning
    curve compares like with like.
    """

    def __init__(self, env: gym.Env, seeds: Sequence[int]):
        super().__init__(env)
        self.seeds = [int(s) for s in seeds]
        self._i = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is None:
            seed = self.seeds[self._i % len(self.seeds)]
            self._i += 1
        return self.env.reset(seed=seed, options=options)


def _run_config(cfg: Mapping[str, Any]):
    from agents.run_config import load_run_config

    return load_run_config(cfg["run_config"])


def _base_controller(cfg: Mapping[str, Any], env: Any):
    """The analytic controller of the run config (or ``cfg['controller']``), matched to env."""
    from agents.run_config import make_controller

    run = _run_config(cfg)
    spec = cfg.get("controller")
    return make_controller(run, env.unwrapped, spec)


def feature_names(cfg: Mapping[str, Any], base_env: Any, residual: bool) -> tuple[list[str], list[int]]:
    """Names of the agent's observation entries and their indices in the wrapped observation."""
    names = sorted(base_env.obs_index, key=base_env.obs_index.get)
    if residual and cfg["residual"].get("include_base_action_in_obs", False):
        names = names + ["u_base"]
    exclude = list(cfg.get("obs_exclude") or [])
    unknown = sorted(set(exclude) - set(names))
    if unknown:
        raise ConfigError(f"obs_exclude names {unknown} not in the observation {names}")
    keep = [i for i, n in enumerate(names) if n not in exclude]
    return [names[i] for i in keep], keep


def eval_env_settings(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Env settings of evaluation: ``env_overrides`` without ``t_final`` (the run config's full
    horizon), then ``eval_env_overrides``."""
    out = {k: v for k, v in (cfg.get("env_overrides") or {}).items() if k != "t_final"}
    return {**out, **(cfg.get("eval_env_overrides") or {})}


def build_env(cfg: Mapping[str, Any], residual: bool, evaluation: bool = False) -> gym.Env:
    """One wrapped training (or EvalCallback) environment for ``cfg`` (see module docstring)."""
    from agents.learning.residual import ResidualActionWrapper, make_rescaled_env
    from agents.run_config import make_env

    run = _run_config(cfg)
    overrides = eval_env_settings(cfg) if evaluation else dict(cfg.get("env_overrides") or {})
    overrides["normalize_obs"] = False  # VecNormalize normalises; the base reads raw obs
    base = make_env(run, **overrides)
    if residual:
        r = cfg["residual"]
        env: gym.Env = ResidualActionWrapper(
            base, _base_controller(cfg, base), scale=float(r.get("scale", 1e3)),
            include_base_action_in_obs=bool(r.get("include_base_action_in_obs", False)),
            base_obs_scale=r.get("base_obs_scale"))
    else:
        env = make_rescaled_env(base, cfg["scratch"].get("u_limit"))
    _, keep = feature_names(cfg, base, residual)
    if len(keep) != env.observation_space.shape[0]:
        env = SelectObservation(env, keep)
    return env


# --- model construction ----------------------------------------------------------------------
def _policy_kwargs(pk: Mapping[str, Any] | None) -> dict[str, Any]:
    import torch.nn as nn

    pk = dict(pk or {})
    act = pk.get("activation_fn")
    if isinstance(act, str):
        name = _ACTIVATIONS.get(act.lower(), act)
        if not hasattr(nn, name):
            raise ConfigError(f"unknown activation_fn {act!r}; use one of {sorted(_ACTIVATIONS)}")
        pk["activation_fn"] = getattr(nn, name)
    return pk


def _hyperparams(cfg: Mapping[str, Any], residual: bool) -> dict[str, Any]:
    hp = dict(cfg.get("hyperparams") or {})
    extra = cfg["residual" if residual else "scratch"].get("hyperparams") or {}
    hp = _deep_update(hp, extra)
    if residual and cfg["algo"] == "ppo" and cfg["residual"].get("log_std_init") is not None:
        hp.setdefault("policy_kwargs", {})["log_std_init"] = float(cfg["residual"]["log_std_init"])
    return hp


def make_model(cfg: Mapping[str, Any], residual: bool, venv: Any, seed: int = 0,
               tb_dir: str | None = None, verbose: int = 0):
    """The SB3 model of a (loaded) train config on ``venv``; residual agents zero-initialised."""
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    algo = cfg["algo"]
    hp = _hyperparams(cfg, residual)
    policy = hp.pop("policy", "MlpPolicy")
    hp["policy_kwargs"] = _policy_kwargs(hp.get("policy_kwargs"))
    noise_type = hp.pop("noise_type", None)
    noise_std = hp.pop("noise_std", None)
    if residual and cfg["residual"].get("noise_std") is not None and algo == "td3":
        noise_type, noise_std = "normal", float(cfg["residual"]["noise_std"])
    if noise_type is not None:
        if noise_type != "normal":
            raise ConfigError(f"noise_type must be 'normal', got {noise_type!r}")
        n = venv.action_space.shape[0]
        hp["action_noise"] = NormalActionNoise(np.zeros(n), float(noise_std) * np.ones(n))
    cls = {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]
    model = cls(policy, venv, seed=seed, tensorboard_log=tb_dir, verbose=verbose, device="cpu", **hp)
    if residual and cfg["residual"].get("zero_init", True):
        zero_init_final_layer(model, cfg["residual"].get("log_std_init"))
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


# --- callbacks -------------------------------------------------------------------------------
_LAZY: dict[str, type] = {}


def _callback_classes() -> dict[str, type]:
    """SB3 callback classes, defined on first use (SB3 imports torch: slow at CLI start)."""
    if _LAZY:
        return _LAZY
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class ActorFreezeCallback(BaseCallback):
        """Hold the actor fixed for the first ``warmup_steps`` environment steps (critic
        warm-up): its parameters get ``requires_grad = False``, so the optimiser skips them
        while the critic (SAC/TD3) or value head (PPO) trains on the base policy's data."""

        def __init__(self, warmup_steps: int, verbose: int = 0):
            super().__init__(verbose)
            self.warmup_steps = int(warmup_steps)
            self.frozen = False

        def actor_parameters(self) -> list[torch.nn.Parameter]:
            policy = self.model.policy
            if hasattr(policy, "action_net"):  # PPO: policy MLP, action head and log-std
                params = list(policy.mlp_extractor.policy_net.parameters())
                params += list(policy.action_net.parameters())
                if isinstance(getattr(policy, "log_std", None), torch.nn.Parameter):
                    params.append(policy.log_std)
                return params
            return list(policy.actor.parameters())  # SAC / TD3 (target actor follows by polyak)

        def _set(self, frozen: bool) -> None:
            for p in self.actor_parameters():
                p.requires_grad_(not frozen)
            self.frozen = frozen
            self.logger.record("train/actor_frozen", float(frozen))

        def _on_training_start(self) -> None:
            if self.warmup_steps > 0:
                self._set(True)

        def _on_step(self) -> bool:
            if self.frozen and self.num_timesteps >= self.warmup_steps:
                self._set(False)
            return True

        def _on_rollout_end(self) -> None:  # PPO trains right after the rollout
            if self.frozen and self.num_timesteps >= self.warmup_steps:
                self._set(False)

    class SaveVecNormalizeOnBest(BaseCallback):
        """Save the training VecNormalize beside ``best_model.zip`` each time it is written."""

        def __init__(self, path: str):
            super().__init__(0)
            self.path = path

        def _on_step(self) -> bool:
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(self.path)
            return True

    _LAZY.update(ActorFreezeCallback=ActorFreezeCallback, SaveVecNormalizeOnBest=SaveVecNormalizeOnBest)
    return _LAZY


def __getattr__(name: str) -> Any:  # PEP 562: agents.learning.training.ActorFreezeCallback etc.
    if name in ("ActorFreezeCallback", "SaveVecNormalizeOnBest"):
        return _callback_classes()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- training --------------------------------------------------------------------------------
def _progress_bar_available() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def train(algo: str, residual: bool = False, config_path: str | Path | None = None,
          timesteps: int | None = None, seed: int = 0, out: str | Path = "runs/rl",
          run_config: str | Path | None = None, controller: str | Path | None = None,
          env_overrides: Mapping[str, Any] | None = None,
          overrides: Mapping[str, Any] | None = None, progress_bar: bool = True,
          verbose: int = 0) -> dict[str, Any]:
    """Train one agent and save everything into ``out``; returns the train summary.

    Args:
        algo: "ppo", "sac" or "td3".
        residual: learn u = u_base + scale a on top of the analytic controller (else u = u_limit a).
        config_path: train YAML (default ``configs/train/ALGO.yaml``).
        timesteps: environment steps (default the YAML's ``n_timesteps``).
        seed: the one seed: python/numpy/torch (``set_random_seed``), the model, env i gets
            seed + i; EvalCallback episodes use the YAML's held-out ``eval.seeds``.
        out: run directory.
        run_config, controller: replace the YAML's run config / base-controller spec.
        env_overrides: env settings on top of the YAML's (e.g. ``{"v0_max": 24.0}``); they
            apply to the training and the evaluation environments.
        overrides: dotted train-config keys, e.g. ``{"hyperparams.learning_rate": 1e-3}``.
        progress_bar: SB3's tqdm/rich bar (silently off if either is missing).
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    cfg = load_train_config(algo, config_path, overrides)
    if run_config is not None:
        cfg["run_config"] = str(Path(run_config).resolve())
    if controller is not None:
        cfg["controller"] = str(Path(controller).resolve())
    if env_overrides:
        cfg["env_overrides"] = {**cfg["env_overrides"], **env_overrides}
    timesteps = int(timesteps if timesteps is not None else cfg.get("n_timesteps", 10_000))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(int(cfg["torch_threads"]))
    set_random_seed(seed)  # python random, numpy, torch: the one place seeds are set

    n_envs = int(cfg["n_envs"])
    hp = _hyperparams(cfg, residual)
    gamma = float(hp.get("gamma", 0.99))
    norm = {"norm_obs": True, "norm_reward": False, "clip_obs": 10.0, "clip_reward": 10.0,
            **cfg["normalize"]}
    venv = make_vec_env(lambda: build_env(cfg, residual), n_envs=n_envs, seed=seed,
                        monitor_dir=str(out / "monitor"), vec_env_cls=DummyVecEnv)
    venv = VecNormalize(venv, gamma=gamma, **norm)

    ev = cfg["eval"]
    eval_seeds = list(ev.get("seeds") or [100_000 + i for i in range(int(ev.get("n_episodes", 3)))])
    n_eval = int(ev.get("n_episodes", len(eval_seeds)))
    eval_env = DummyVecEnv([lambda: Monitor(FixedSeedCycle(build_env(cfg, residual, evaluation=True),
                                                           eval_seeds))])
    eval_env = VecNormalize(eval_env, training=False, norm_obs=norm["norm_obs"], norm_reward=False,
                            clip_obs=norm["clip_obs"], gamma=gamma)

    tb_dir = str(out / "tb")
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        tb_dir = None
    model = make_model(cfg, residual, venv, seed, tb_dir, verbose)
    initial_action = check_zero_initial_action(model) if residual else None
    if residual and cfg["residual"].get("zero_init", True) and initial_action != 0.0:
        raise RuntimeError(f"residual agent's initial deterministic action is {initial_action}, not 0")

    classes = _callback_classes()
    eval_freq = max(int(ev.get("freq", 10_000)) // n_envs, 1)
    callbacks = [
        EvalCallback(eval_env, n_eval_episodes=n_eval, eval_freq=eval_freq, log_path=str(out),
                     best_model_save_path=str(out), deterministic=True, verbose=0,
                     callback_on_new_best=classes["SaveVecNormalizeOnBest"](
                         str(out / "vecnormalize_best.pkl"))),
        CheckpointCallback(save_freq=max(int(cfg["checkpoint_freq"]) // n_envs, 1),
                           save_path=str(out / "checkpoints"), save_vecnormalize=True),
    ]
    warmup = int(cfg["residual"].get("warmup_steps", 0)) if residual else 0
    if warmup > 0:
        callbacks.append(classes["ActorFreezeCallback"](warmup))

    resolved = _resolved(cfg, residual, timesteps, seed, venv, eval_seeds, n_eval, hp)
    dump_yaml(resolved, out / "resolved_config.yaml")
    bar = bool(progress_bar) and _progress_bar_available()
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=CallbackList(callbacks), progress_bar=bar,
                tb_log_name=f"{algo}{'_residual' if residual else ''}_s{seed}")
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    summary = {"algo": algo, "residual": residual, "seed": seed, "timesteps": int(model.num_timesteps),
               "timesteps_requested": timesteps, "wall_clock_s": wall,
               "steps_per_s": model.num_timesteps / wall if wall > 0 else math.nan,
               "initial_max_abs_action": initial_action, "n_envs": n_envs,
               "torch_threads": int(cfg["torch_threads"]), "platform": platform.platform()}
    (out / "train_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    venv.close()
    eval_env.close()
    return summary


def _resolved(cfg: Mapping[str, Any], residual: bool, timesteps: int, seed: int, venv: Any,
              eval_seeds: list[int], n_eval: int, hp: Mapping[str, Any]) -> dict[str, Any]:
    """Everything needed to rebuild the agent's inputs and outputs (see load_policy_dir)."""
    import stable_baselines3
    import torch

    from agents.run_config import controller_dict

    env0 = venv.venv.envs[0]
    base = env0.unwrapped
    names, keep = feature_names(cfg, base, residual)
    run = _run_config(cfg)
    out = {k: v for k, v in cfg.items() if k not in ("hyperparams",)}
    out.update({
        "residual_agent": residual, "seed": seed, "timesteps": timesteps,
        "hyperparams_resolved": {k: (v if not isinstance(v, Mapping) else dict(v))
                                 for k, v in hp.items()},
        "env_resolved": base.resolved_config(), "run_config_resolved": {
            "env": dict(run.env), "x0": run.x0, "band": run.band, "seed": run.seed},
        "obs_dim": int(base.observation_space.shape[0]), "features": names,
        "feature_indices": keep, "eval_seeds": eval_seeds,
        "eval_episodes": n_eval,
        "versions": {"stable_baselines3": str(stable_baselines3.__version__),
                     "torch": str(torch.__version__), "gymnasium": str(gym.__version__)},
    })
    if residual:
        out["controller_resolved"] = controller_dict(run, cfg.get("controller"))
        out["residual_resolved"] = {"scale": float(cfg["residual"].get("scale", 1e3)),
                                    "include_base_action_in_obs":
                                        bool(cfg["residual"].get("include_base_action_in_obs", False)),
                                    "base_obs_scale": env0.get_wrapper_attr("base_obs_scale")}
    else:
        out["u_limit_resolved"] = float(env0.get_wrapper_attr("u_limit"))
    return out


# --- loading ---------------------------------------------------------------------------------
class LearnedPolicy:
    """A trained SB3 agent as a :class:`~agents.policy.Policy` on raw observations.

    ``predict(obs)``: select the training features, (residual) call the base controller once
    on the raw observation and append its scaled action if trained so, normalise with the
    saved VecNormalize statistics, run the network (deterministic by default), and map the
    agent's a in [-1, 1] to u (rad/s^3): ``u_base + scale a`` (residual) or the
    ``RescaleAction`` map onto [-u_limit, u_limit] (from scratch). ``reset(seed)`` resets the
    base controller. ``eta_hat`` exposes the base controller's estimates (residual only).
    """

    def __init__(self, model: Any, vecnormalize: Any, resolved: Mapping[str, Any],
                 base_policy: Any = None):
        self.model = model
        self.vecnormalize = vecnormalize
        self.resolved = dict(resolved)
        self.base_policy = base_policy
        self.residual = bool(resolved["residual_agent"])
        self.keep = np.asarray(resolved["feature_indices"], dtype=np.int64)
        self.obs_dim = int(resolved["obs_dim"])
        if self.residual:
            r = resolved["residual_resolved"]
            self.scale = float(r["scale"])
            self.include_base = bool(r["include_base_action_in_obs"])
            self.base_obs_scale = float(r["base_obs_scale"])
            self.u_max = float(resolved["env_resolved"]["u_max_resolved"])
        else:
            self.u_limit = float(resolved["u_limit_resolved"])

    @property
    def eta_hat(self) -> np.ndarray:
        """The base controller's eta_hat (AttributeError for agents without a base)."""
        if self.base_policy is None or not hasattr(self.base_policy, "eta_hat"):
            raise AttributeError("eta_hat: this policy has no adaptive base controller")
        return self.base_policy.eta_hat

    @eta_hat.setter
    def eta_hat(self, value: np.ndarray) -> None:  # the Monte Carlo harness sets eta_hat0
        if self.base_policy is None or not hasattr(self.base_policy, "eta_hat"):
            raise AttributeError("eta_hat: this policy has no adaptive base controller")
        self.base_policy.eta_hat = value

    def reset(self, seed: int | None = None) -> None:
        if self.base_policy is not None and hasattr(self.base_policy, "reset"):
            self.base_policy.reset(seed)

    def features(self, obs: np.ndarray, u_base: np.ndarray | None) -> np.ndarray:
        """The network's (normalised) input for raw observations ``obs`` (n, obs_dim)."""
        full = obs
        if self.residual and self.include_base:
            extra = np.clip(u_base, -self.u_max, self.u_max) / self.base_obs_scale
            full = np.concatenate([obs, extra.astype(np.float32)], axis=1)
        feat = full[:, self.keep].astype(np.float32)
        if self.vecnormalize is not None and self.vecnormalize.norm_obs:
            feat = self.vecnormalize.normalize_obs(feat).astype(np.float32)
        return feat

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs2 = obs.reshape(1, -1) if single else obs
        if obs2.ndim != 2 or obs2.shape[1] != self.obs_dim:
            raise ValueError(f"observation must have shape ({self.obs_dim},) or (n, {self.obs_dim}) "
                             f"(the raw environment observation), got {obs.shape}")
        u_base = None
        if self.residual:
            raw = obs if single else obs2
            es = episode_start if not single else None
            if single and episode_start is not None and np.any(episode_start):
                self.reset()
            ub, _ = self.base_policy.predict(raw, state=None, episode_start=es, deterministic=True)
            u_base = np.asarray(ub, dtype=np.float64).reshape(-1, 1)
        a, _ = self.model.predict(self.features(obs2, u_base), deterministic=deterministic)
        a = np.clip(np.asarray(a, dtype=np.float64).reshape(-1, 1), -1.0, 1.0)
        if self.residual:
            u = (u_base + self.scale * a).astype(np.float32)
        else:
            u = rescale_action_f32(a, self.u_limit)
        return (u[0] if single else u), state


def rescale_action_f32(a: np.ndarray, u_limit: float) -> np.ndarray:
    from agents.learning.residual import rescale_action

    return rescale_action(a.astype(np.float32), u_limit)


def load_policy_dir(path: str | Path, env: Any = None, which: str = "final") -> LearnedPolicy:
    """Load a run directory written by :func:`train` as a Policy on raw observations.

    Args:
        path: the run directory (``model.zip``, ``vecnormalize.pkl``, ``resolved_config.yaml``).
        env: the environment the policy will act in; the residual base controller is built
            for its dt and quantizer (as :func:`agents.run_config.make_controller` does). None:
            an environment from the saved config.
        which: "final" (model.zip) or "best" (best_model.zip, the best EvalCallback mean).
    """
    from stable_baselines3 import PPO, SAC, TD3

    path = Path(path)
    resolved = load_yaml(path / "resolved_config.yaml")
    if which not in ("final", "best"):
        raise ConfigError(f"which must be 'final' or 'best', got {which!r}")
    model_file = path / ("model.zip" if which == "final" else "best_model.zip")
    vn_file = path / ("vecnormalize.pkl" if which == "final" else "vecnormalize_best.pkl")
    if not model_file.is_file():
        raise ConfigError(f"no {model_file.name} in {path}")
    cls = {"ppo": PPO, "sac": SAC, "td3": TD3}[resolved["algo"]]
    model = cls.load(model_file, device="cpu")
    vecnormalize = None
    if vn_file.is_file():
        with vn_file.open("rb") as fh:
            vecnormalize = pickle.load(fh)  # a VecNormalize without its venv: stats only
    base_policy = None
    if resolved["residual_agent"]:
        from agents.run_config import RunConfig, make_controller, make_env

        run = RunConfig(env=resolved["run_config_resolved"]["env"],
                        controller=resolved["controller_resolved"])
        if env is None:
            env = make_env(run, **eval_env_settings(resolved))
        base_policy = make_controller(run, env.unwrapped if hasattr(env, "unwrapped") else env)
    return LearnedPolicy(model, vecnormalize, resolved, base_policy)


# --- CLI ---------------------------------------------------------------------------------------
def _parse_kv(items: Sequence[str] | None, what: str) -> dict[str, Any]:
    import yaml

    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"{what} must look like KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        out[key.strip()] = yaml.safe_load(value)
    return out


def _add_train(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, choices=ALGOS)
    p.add_argument("--residual", action="store_true",
                   help="learn a residual u = u_base + scale*a on top of the analytic controller")
    p.add_argument("--config", default=None, help="train YAML (default configs/train/ALGO.yaml)")
    p.add_argument("--timesteps", type=int, default=None, help="environment steps (default: YAML)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--run-config", default=None, help="run config YAML (default: the train YAML's)")
    p.add_argument("--controller", default=None, help="base controller YAML (residual agents)")
    p.add_argument("--env", action="append", metavar="KEY=VALUE",
                   help="env setting for training and evaluation, e.g. v0_max=24 (repeatable)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="train-config override, dotted, e.g. hyperparams.learning_rate=1e-3")
    p.add_argument("--no-progress-bar", action="store_true")
    p.add_argument("--verbose", type=int, default=0)


@command("train", "train a PPO/SAC/TD3 agent (from scratch or residual) with Stable-Baselines3")(_add_train)
def _run_train(args: argparse.Namespace) -> int:
    summary = train(args.algo, residual=args.residual, config_path=args.config,
                    timesteps=args.timesteps, seed=args.seed, out=args.out,
                    run_config=args.run_config, controller=args.controller,
                    env_overrides=_parse_kv(args.env, "--env"), overrides=_parse_kv(args.set, "--set"),
                    progress_bar=not args.no_progress_bar, verbose=args.verbose)
    print(json.dumps(summary, indent=2))
    return 0
