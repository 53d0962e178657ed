"""A run directory of :func:`agents.learning.training.train` loaded back as a Policy on raw observations.

:func:`load_policy_dir` reads ``resolved_config.yaml``, ``model.zip`` (or
``best_model.zip``) and the VecNormalize statistics, rebuilds the residual base controller
for the environment it will act in, and returns a :class:`LearnedPolicy`, which follows
:class:`agents.policy.Policy`: raw observation (obs_dim,) or (n, obs_dim) in, u (rad/s^3)
out. :func:`load_run_policy` (what :func:`agents.policy.load_policy` calls for a run
directory) puts it on the observations of the environment it acts in: the RL ids observe the
entries scaled (``normalize_obs=True``) while every agent trained on raw ones.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.atomic import check_zip, load_pickle
from agents.control.task_adapter import check_observation
from agents.learning.config import run_files
from agents.learning.envs import eval_env_settings
from agents.learning.model import algo_class
from agents.learning.residual import rescale_map, residual_input, residual_units, u_per_action
from agents.paths import CONFIG_DIR
from agents.run_config import (
    RunConfig,
    controller_dict,
    env_settings,
    load_run_config,
    make_controller,
    make_env,
)
from predef_env.config import ConfigError, load_yaml

__all__ = ["LearnedPolicy", "load_policy_dir", "load_run_policy", "model_run_config",
           "env_kwargs_of", "deterministic_actor", "saved_actor", "saved_mlp"]


class LearnedPolicy:
    """A trained SB3 agent as a :class:`~agents.policy.Policy` on raw observations.

    ``predict(obs)``: select the training features, (residual) call the base controller once
    on the raw observation and append its scaled action if trained so, normalise with the
    saved VecNormalize statistics, run the network (deterministic by default), and map the
    agent's a in [-1, 1] to the env's action: ``u_base + scale a`` (residual; scale in rad/s^3,
    divided by :func:`~agents.learning.residual.u_per_action` of the trained env, as the
    trainers' wrappers do) or the ``RescaleAction`` map onto [-u_limit, u_limit] (from scratch;
    ``u_limit_resolved`` is already in the env's action units). ``reset(seed)`` resets the
    base controller. ``eta_hat`` exposes the base controller's estimates (residual only);
    ``last_u_base`` is the base controller's action (n, 1) of the latest ``predict`` (None
    from scratch).
    ``model`` may be a ``functools.partial`` that loads it (:func:`load_policy_dir` with
    ``actor``, the float64 deterministic actor, given): it is loaded on first use, i.e. for
    stochastic actions only.
    """

    def __init__(self, model: Any, vecnormalize: Any, resolved: Mapping[str, Any],
                 base_policy: Any = None, actor: Any = None):
        self._model = model
        self.vecnormalize = vecnormalize
        self.resolved = dict(resolved)
        self.base_policy = base_policy
        self.last_u_base: np.ndarray | None = None
        self.residual = bool(resolved["residual_agent"])
        self.keep = np.asarray(resolved["feature_indices"], dtype=np.int64)
        self.obs_dim = int(resolved["obs_dim"])
        if actor is None and resolved.get("backend", "sb3") == "sb3":
            actor = deterministic_actor(self.model)
        self._actor = actor
        if self.residual:
            r = resolved["residual_resolved"]
            self.scale = float(r["scale"])
            self.include_base = bool(r["include_base_action_in_obs"])
            self.base_obs_scale = float(r["base_obs_scale"])
            env_resolved = resolved["env_resolved"]
            self.u_max = float(env_resolved["u_max_resolved"])  # rad/s^3
            self.u_per_action = u_per_action(self.u_max, env_resolved.get("action_units", "u"))
            # runs from before residual.clip_base recorded nothing: they added u_base unclipped
            self.action_scale, self.base_bound = residual_units(
                self.scale, self.u_max, self.u_per_action, bool(r.get("clip_base", False)))
        else:
            self.u_limit = float(resolved["u_limit_resolved"])
            self._to_u = rescale_map(self.u_limit)

    @property
    def model(self) -> Any:
        """The SB3 (or sbx) model; loaded on first use where :func:`load_policy_dir` gave a
        loader (deterministic actions need only the actor's weights)."""
        if isinstance(self._model, functools.partial):
            self._model = self._model()
        return self._model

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
            extra = (np.clip(u_base * self.u_per_action, -self.u_max, self.u_max)
                     / self.base_obs_scale)
            full = np.concatenate([obs, extra.astype(np.float32)], axis=1)
        feat = full[:, self.keep].astype(np.float32)
        if self.vecnormalize is not None and self.vecnormalize.norm_obs:
            feat = self.vecnormalize.normalize_obs(feat).astype(np.float32)
        return feat

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = check_observation(observation, self.obs_dim, np.float32)
        single = obs.ndim == 1
        obs2 = obs.reshape(1, -1) if single else obs
        u_base = None
        if self.residual:
            raw = obs if single else obs2
            es = episode_start if not single else None
            if single and episode_start is not None and np.any(episode_start):
                self.reset()
            ub, _ = self.base_policy.predict(raw, state=None, episode_start=es, deterministic=True)
            u_base = np.asarray(ub, dtype=np.float64).reshape(-1, 1)
        self.last_u_base = u_base  # what an exported residual network takes as its u_base
        feat = self.features(obs2, u_base)
        if deterministic and self._actor is not None:
            a = self._actor(feat)
        else:
            a, _ = self.model.predict(feat, deterministic=False)
        a = np.clip(np.asarray(a, dtype=np.float64).reshape(-1, 1), -1.0, 1.0)
        if self.residual:
            u = residual_input(u_base, a, self.action_scale, self.base_bound).astype(np.float32)
        else:
            u = self._to_u(a)
        return (u[0] if single else u), state


# what load_policy_dir and model_run_config read from resolved_config.yaml
_RESOLVED_KEYS = ("algo", "residual_agent", "feature_indices", "obs_dim", "run_config_resolved")


def read_resolved(path: Path) -> dict[str, Any]:
    """``path/resolved_config.yaml``; ConfigError naming a key it lacks."""
    resolved = load_yaml(path / "resolved_config.yaml")
    missing = [k for k in _RESOLVED_KEYS if k not in resolved]
    if missing:
        raise ConfigError(f"{path / 'resolved_config.yaml'} lacks {missing}: not a run "
                          "directory written by predef train")
    return resolved


def load_policy_dir(path: str | Path, env: Any = None, which: str = "final") -> LearnedPolicy:
    """Load a run directory written by :func:`train` as a Policy on raw observations.

    Args:
        path: the run directory (``model.zip``, ``vecnormalize.pkl``, ``resolved_config.yaml``).
        env: the environment the policy will act in; the residual base controller is built
            for its dt and quantizer (as :func:`agents.run_config.make_controller` does). None:
            an environment from the saved config.
        which: "final" (model.zip) or "best" (best_model.zip, the best EvalCallback mean).
    """
    path = Path(path)
    resolved = read_resolved(path)
    if which not in ("final", "best"):
        raise ConfigError(f"which must be 'final' or 'best', got {which!r}")
    model_file, vn_file = run_files(path, which)
    if not model_file.is_file():
        raise ConfigError(f"no {model_file.name} in {path}")
    check_zip(model_file)  # a truncated or corrupt file is named here, not deep in torch
    backend = resolved.get("backend", "sb3")
    if backend == "sb3":  # small networks, small batches: more threads only contend (as in training)
        import torch

        torch.set_num_threads(int(resolved.get("torch_threads", 1)))
    cls = algo_class(resolved["algo"], backend)
    model = functools.partial(cls.load, model_file, **({"device": "cpu"} if backend == "sb3" else {}))
    actor = saved_actor(model_file) if backend == "sb3" else None
    if actor is None:
        model = model()
    vecnormalize = None
    if vn_file.is_file():
        vecnormalize = load_pickle(vn_file)  # a VecNormalize without its venv: stats only
    base_policy = None
    if resolved["residual_agent"]:
        run = RunConfig(env=resolved["run_config_resolved"]["env"],
                        controller=resolved["controller_resolved"])
        if env is None:
            env = make_env(run, **eval_env_settings(resolved))
        base_policy = make_controller(run, env.unwrapped if hasattr(env, "unwrapped") else env)
    return LearnedPolicy(model, vecnormalize, resolved, base_policy, actor)


def load_run_policy(path: str | Path, env: Any = None, which: str = "final") -> Any:
    """A ``predef train`` run directory as a Policy on the observations ``env`` emits.

    :func:`load_policy_dir` on ``env`` (None: the model's own evaluation environment,
    :func:`model_run_config`), wrapped in
    :class:`~agents.control.task_adapter.RawObservationPolicy` where ``env`` scales its
    observations (the RL ids, ``normalize_obs=True``): the trainers build their envs with
    ``normalize_obs=False`` and normalise with VecNormalize, so the network and the residual
    base controller read raw entries. The returned policy carries ``env_id`` and
    ``env_kwargs`` (:func:`env_kwargs_of`): ``gym.make(policy.env_id, **policy.env_kwargs)``
    is the environment it was trained for.
    """
    from agents.control.task_adapter import RawObservationPolicy, TaskAdapter  # noqa: PLC0415

    path = Path(path)
    run = model_run_config(path)
    if env is None:
        env = make_env(run)
    policy = load_policy_dir(path, env, which)
    base = getattr(env, "unwrapped", env)
    if getattr(getattr(base, "config", None), "normalize_obs", False):
        if isinstance(policy.base_policy, TaskAdapter):  # the base reads raw entries too
            policy.base_policy.obs_scale = None
        policy = RawObservationPolicy(policy, env)
    policy.env_id = run.env_id
    policy.env_kwargs = env_kwargs_of(run)
    return policy


def env_kwargs_of(run: RunConfig) -> dict[str, Any]:
    """The settings of ``run.env`` that differ from its registered id's (all of them
    without an id): what ``gym.make(run.env_id, **kwargs)`` needs on top."""
    if run.env_id is None:
        return dict(run.env)
    registered = env_settings(RunConfig(env_id=run.env_id))
    return {k: v for k, v in run.env.items() if registered.get(k, object()) != v}


def deterministic_actor(model: Any):
    """The deterministic action of an SB3 PPO/SAC/TD3 model, in float64: features (n, d) -> a (n, 1).

    The same modules as ``model.predict(obs, deterministic=True)`` (PPO: the Gaussian's mean;
    SAC: tanh of it; TD3: the actor, which ends in tanh), in float64. Float32 matrix
    products round differently for a batch than for one row (about 1e-7 here), which the
    action scale (thousands of rad/s^3) would carry into u; in float64 the batched and the
    per-episode evaluation agree to rounding (1e-9), and the actions differ from SB3's float32
    ``predict`` by its own rounding only.

    The weights are copied when this is called (later training does not change the
    returned function). MLPs of Linear / Tanh / ReLU layers (SB3's ``MlpPolicy``) run as numpy
    matrix products: for the few rows of an evaluation several times faster than a torch
    call, whose fixed per-call overhead dominates there; other modules run through a float64
    copy of the torch modules.
    """
    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO / A2C
        parts, squash = [policy.pi_features_extractor, policy.mlp_extractor.policy_net,
                         policy.action_net], False
    elif hasattr(policy.actor, "latent_pi"):  # SAC
        parts, squash = [policy.actor.features_extractor, policy.actor.latent_pi, policy.actor.mu], True
    else:  # TD3
        parts, squash = [policy.actor.features_extractor, policy.actor.mu], False
    layers = _numpy_layers(parts)
    if layers is None:
        return _torch_actor(parts, squash)
    if squash:
        layers.append(("tanh", None, None))
    return _numpy_actor(layers)


class NumpyMLP:
    """features (n, d) -> a (n, k): ``layers`` ((kind, W^T, b), float64) applied in turn.

    ``kind`` is ``linear`` (``h @ W^T + b``), ``tanh`` or ``relu``; :mod:`agents.learning.export`
    writes the same layers as an ONNX or TorchScript graph.
    """

    def __init__(self, layers: list[tuple[str, Any, Any]]):
        self.layers = layers

    def __call__(self, features: np.ndarray) -> np.ndarray:
        h = np.asarray(features, dtype=np.float64)
        h = h.reshape(h.shape[0], -1)
        for kind, weight, bias in self.layers:
            if kind == "linear":
                h = h @ weight
                if bias is not None:
                    h += bias
            elif kind == "tanh":
                h = np.tanh(h)
            elif kind == "relu":
                h = np.maximum(h, 0.0)
        return h


def _numpy_actor(layers: list[tuple[str, Any, Any]]) -> NumpyMLP:
    return NumpyMLP(layers)


def saved_actor(model_file: str | Path) -> NumpyMLP | None:
    """:func:`deterministic_actor` of a saved SB3 MLP model, from its weights alone, or None.

    Reads ``model.zip``'s policy weights (SB3's ``load_from_zip_file``) without building the
    model: building it builds its optimiser, whose first call imports ``torch._dynamo``
    (seconds of start-up that inference does not need). See :func:`saved_mlp`.
    """
    found = saved_mlp(model_file)
    return None if found is None else found[0]


def saved_mlp(model_file: str | Path) -> tuple[NumpyMLP, bool, dict[str, Any]] | None:
    """The deterministic actor of a saved SB3 MLP model, whether it squashes, and its data.

    The MLP (``MlpPolicy``: PPO's ``mlp_extractor.policy_net`` then ``action_net``, SAC's
    ``actor.latent_pi`` then ``actor.mu`` then tanh, TD3's ``actor.mu``) is rebuilt from the
    Linear layers' weights and the saved ``activation_fn`` (after every layer but the last,
    as SB3's ``create_mlp``). Returns ``(actor, squash, data)``: ``squash`` is True where
    the actor ends in tanh (SAC, TD3: SB3 then unscales the action onto the action space;
    PPO's mean is clipped to it instead), ``data`` the zip's saved attributes
    (``observation_space``, ``action_space``, ...). None (the caller loads the model) for
    anything else: another features extractor, gSDE, an activation other than tanh / ReLU.
    """
    import inspect

    import torch
    from stable_baselines3.common.save_util import load_from_zip_file
    from stable_baselines3.common.torch_layers import FlattenExtractor

    data, params, _ = load_from_zip_file(model_file, device="cpu", print_system_info=False)
    kwargs = data.get("policy_kwargs") or {}
    cls = data.get("policy_class")
    if params is None or cls is None or data.get("use_sde") or kwargs.get("use_sde"):
        return None
    defaults = inspect.signature(cls.__init__).parameters
    extractor = kwargs.get("features_extractor_class", defaults["features_extractor_class"].default
                           if "features_extractor_class" in defaults else None)
    activation = kwargs.get("activation_fn", defaults["activation_fn"].default
                            if "activation_fn" in defaults else None)
    kinds = {torch.nn.Tanh: "tanh", torch.nn.ReLU: "relu"}
    if extractor is not FlattenExtractor or activation not in kinds:
        return None
    weights = params["policy"]
    if "action_net.weight" in weights:  # PPO / A2C
        prefixes, squash = ["mlp_extractor.policy_net.", "action_net."], False
    elif "actor.latent_pi.0.weight" in weights:  # SAC
        prefixes, squash = ["actor.latent_pi.", "actor.mu."], True
    elif "actor.mu.0.weight" in weights:  # TD3: mu ends in tanh (no weights)
        prefixes, squash = ["actor.mu."], True
    else:
        return None
    linears = []
    for prefix in prefixes:
        if prefix + "weight" in weights:  # one Linear
            stems = [prefix]
        else:  # a Sequential: its Linear layers in index order
            stems = [f"{prefix}{i}." for i in sorted(
                {int(k[len(prefix):].split(".")[0]) for k in weights
                 if k.startswith(prefix) and k.endswith(".weight")})]
        for stem in stems:
            w, b = weights[stem + "weight"], weights.get(stem + "bias")
            if w.ndim != 2 or (linears and linears[-1][0].shape[1] != w.shape[1]):
                return None  # not a chain of Linear layers (e.g. a norm layer)
            linears.append((w.double().numpy().T.copy(), None if b is None else b.double().numpy().copy()))
    layers: list[tuple[str, Any, Any]] = []
    for i, (w, b) in enumerate(linears):
        layers.append(("linear", w, b))
        if i < len(linears) - 1:
            layers.append((kinds[activation], None, None))
    if squash:
        layers.append(("tanh", None, None))
    return _numpy_actor(layers), squash, data


def _numpy_layers(parts: list[Any]) -> list[tuple[str, Any, Any]] | None:
    """(kind, W^T, b) float64 per layer of ``parts`` (modules run in turn), or None where a
    module is not a Linear / Tanh / ReLU / Flatten / Identity or a container of them."""
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor

    plain = {torch.nn.Tanh: "tanh", torch.nn.ReLU: "relu", torch.nn.Flatten: "flatten",
             torch.nn.Identity: "identity"}
    layers: list[tuple[str, Any, Any]] = []

    def walk(module: Any) -> bool:
        if type(module) in (torch.nn.Sequential, FlattenExtractor):
            return all(walk(m) for m in module.children())
        if type(module) is torch.nn.Linear:
            w = module.weight.detach().cpu().double().numpy().T.copy()
            b = None if module.bias is None else module.bias.detach().cpu().double().numpy().copy()
            layers.append(("linear", w, b))
            return True
        if type(module) in plain:
            if plain[type(module)] in ("tanh", "relu"):
                layers.append((plain[type(module)], None, None))
            return True
        return False

    return layers if all(walk(m) for m in parts) else None


def _torch_actor(parts: list[Any], squash: bool):
    """``parts`` (then tanh if ``squash``) as a float64 copy of the torch modules."""
    import copy

    import torch

    net = torch.nn.Sequential(*[copy.deepcopy(m) for m in parts]).double().eval()
    if squash:
        net.append(torch.nn.Tanh())

    def act(features: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return net(torch.as_tensor(np.asarray(features, dtype=np.float64))).numpy()

    return act


def model_run_config(path: str | Path) -> RunConfig:
    """The run config a model directory was trained on, with its evaluation env settings.

    From ``resolved_config.yaml``: the run config's env (and ``env_id``) plus the train
    config's evaluation settings (:func:`~agents.learning.envs.eval_env_settings`: the
    ``env_overrides`` without ``t_final``, then ``eval_env_overrides``), its ``x0``, ``band``
    and ``seed``; the controller is the residual agent's base controller, else the run
    config's (when its YAML is still there).
    """
    path = Path(path)
    resolved = read_resolved(path)
    run = resolved["run_config_resolved"]
    controller = resolved.get("controller_resolved")
    if controller is None and Path(resolved.get("run_config", "")).is_file():
        controller = controller_dict(load_run_config(resolved["run_config"]), resolved.get("controller"))
    return RunConfig(env={**run["env"], **eval_env_settings(resolved)}, env_id=run.get("env_id"),
                     controller=controller if controller is not None else "controller/paper.yaml",
                     x0=run.get("x0"), seed=int(run.get("seed", 0)), band=float(run["band"]),
                     description=f"evaluation settings of {path}", base_dir=str(CONFIG_DIR))
