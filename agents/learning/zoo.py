"""Other people's models: rl_zoo3 run folders and bare Stable-Baselines3 zips as Policies.

An rl_zoo3 run (``python -m rl_zoo3.train ... -f logs/``) is the folder
``logs/ALGO/ENV_N/`` holding the final model ``ENV.zip`` (and ``best_model.zip`` where it
evaluated), and ``ENV/`` with ``config.yml`` (the hyperparameters: ``normalize``,
``env_kwargs``, ``env_wrapper``, ...), ``args.yml`` (the command line: ``env``, ``algo``,
``env_kwargs``) and ``vecnormalize.pkl`` where it normalised; ``ENV`` is the id with ``/``
as ``-``. :func:`read_zoo_folder` reads that layout (either folder, or one of its zips);
:func:`load_sb3_policy` returns an :class:`SB3Policy`, which takes the observations of the
environment as ``gym.make(env_id, **env_kwargs)`` emits them and returns its actions:
``env_wrapper`` observation and action wrappers applied per row, VecNormalize's observation
statistics, the deterministic actor (float64, :func:`agents.learning.loader.saved_mlp`) and
SB3's ``predict`` post-processing (a tanh actor unscaled onto the action space, else
clipped to it). A bare zip is the same without a config: the id comes from the caller
(``--env``), a ``vecnormalize.pkl`` beside it is applied.

The YAML files are read with a safe loader that knows only the ``OrderedDict`` tag rl_zoo3
writes; ``normalize`` strings are parsed as Python literals, not evaluated.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import pickle
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from predef_env.config import ConfigError

__all__ = ["ZooRun", "SB3Policy", "is_zoo_folder", "read_zoo_folder", "load_sb3_policy",
           "check_spaces"]

ZOO_FILES = ("config.yml", "args.yml")
# zoo hyperparameters that change what the model sees in ways a per-row policy cannot redo
_UNSUPPORTED = ("frame_stack", "vec_env_wrapper")


class _ZooLoader(yaml.SafeLoader):
    """SafeLoader plus the ``!!python/object/apply:collections.OrderedDict`` rl_zoo3 dumps."""


def _ordered_dict(loader: yaml.Loader, node: yaml.Node) -> dict[str, Any]:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return {k: v for k, v in pairs}


_ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
                           _ordered_dict)


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        with path.open() as fh:
            data = yaml.load(fh, Loader=_ZooLoader)  # noqa: S506  (safe: one extra tag)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not an rl_zoo3 YAML file ({exc})") from None
    return dict(data or {})


def _params_dir(folder: Path) -> Path | None:
    """The folder holding ``config.yml``/``args.yml``: ``folder`` or its only such child."""
    if any((folder / f).is_file() for f in ZOO_FILES):
        return folder
    children = [c for c in sorted(folder.iterdir()) if c.is_dir()
                and any((c / f).is_file() for f in ZOO_FILES)]
    return children[0] if len(children) == 1 else None


def is_zoo_folder(folder: str | Path) -> bool:
    """Whether ``folder`` is an rl_zoo3 run folder (or its ``ENV/`` params folder)."""
    folder = Path(folder)
    return folder.is_dir() and _params_dir(folder) is not None


@dataclasses.dataclass(frozen=True)
class ZooRun:
    """What an rl_zoo3 run folder holds (:func:`read_zoo_folder`)."""

    run_dir: Path
    env_id: str
    algo: str | None
    model_file: Path
    vecnormalize_file: Path | None
    env_kwargs: Mapping[str, Any]
    env_wrapper: Any


def read_zoo_folder(folder: str | Path, model: str | Path | None = None,
                    env_id: str | None = None) -> ZooRun:
    """Read an rl_zoo3 run folder (the run folder, its params folder or a zip in it).

    Args:
        folder: ``logs/ALGO/ENV_N`` or ``logs/ALGO/ENV_N/ENV``, or a zip in them (the model).
        model: the zip to load (None: ``ENV.zip``, the final model, else ``best_model.zip``).
        env_id: the id when ``args.yml`` is missing (else it must agree with it).

    Raises:
        ConfigError: no model, no env id, VecNormalize statistics missing where
            ``normalize`` is set, or a hyperparameter this loader cannot redo per row.
    """
    folder = Path(folder)
    if folder.suffix == ".zip":  # one of the run's models
        folder, model = folder.parent, folder
    params = _params_dir(folder)
    if params is None:
        raise ConfigError(f"{folder} is not an rl_zoo3 run folder (no ENV/config.yml, "
                          "ENV/args.yml)")
    run_dir = params.parent if params == folder else folder
    config = _read_yaml(params / "config.yml") if (params / "config.yml").is_file() else {}
    args = _read_yaml(params / "args.yml") if (params / "args.yml").is_file() else {}
    zoo_env = args.get("env")
    if zoo_env is None and env_id is None:
        raise ConfigError(f"rl_zoo3 run folder {run_dir} has no args.yml naming its env id: "
                          "pass the id it was trained on (--env)")
    if zoo_env is not None and env_id is not None and str(zoo_env) != env_id:
        raise ConfigError(f"rl_zoo3 run folder {run_dir} was trained on {zoo_env!r}, not on "
                          f"{env_id!r}")
    env_id = str(zoo_env if zoo_env is not None else env_id)
    if model is None:
        names = [f"{params.name}.zip", "best_model.zip"]
        found = [d / n for n in names for d in (run_dir, params) if (d / n).is_file()]
        if not found:
            raise ConfigError(f"rl_zoo3 run folder {run_dir} has no model: expected "
                              f"{' or '.join(names)} in it (rl_zoo3.train writes "
                              f"{names[0]} when training ends)")
        model = found[0]
    for key in _UNSUPPORTED:
        if config.get(key):
            raise ConfigError(f"rl_zoo3 run folder {run_dir} uses {key}={config[key]!r}, which "
                              "this loader does not support (evaluate it with rl_zoo3.enjoy)")
    vn = params / "vecnormalize.pkl"
    # rl_zoo3.enjoy loads the statistics where config.yml sets normalize (without a
    # config.yml: where the file is there)
    normalize = config.get("normalize", False) if config else vn.is_file()
    if isinstance(normalize, str):
        try:
            normalize = ast.literal_eval(normalize)
        except (ValueError, SyntaxError):
            raise ConfigError(f"{params / 'config.yml'}: normalize must be a bool or a dict, got "
                              f"{normalize!r}") from None
    if normalize and not vn.is_file():
        raise ConfigError(f"rl_zoo3 run folder {run_dir} sets normalize but has no {vn.name} "
                          f"in {params}")
    env_kwargs = dict(config.get("env_kwargs") or {})
    if args.get("env_kwargs") is not None:  # rl_zoo3.enjoy: the command line's replace them
        env_kwargs = dict(args["env_kwargs"])
    return ZooRun(run_dir=run_dir, env_id=env_id, algo=args.get("algo"), model_file=Path(model),
                  vecnormalize_file=vn if normalize else None, env_kwargs=env_kwargs,
                  env_wrapper=config.get("env_wrapper"))


def _wrapper_specs(spec: Any) -> list[tuple[type, dict[str, Any]]]:
    """``env_wrapper`` (a name, ``{name: kwargs}`` or a list of them) as (class, kwargs)."""
    if spec is None:
        return []
    out = []
    for item in spec if isinstance(spec, list) else [spec]:
        name, kwargs = (next(iter(item.items())) if isinstance(item, Mapping) else (item, {}))
        module, _, cls = str(name).rpartition(".")
        try:
            out.append((getattr(importlib.import_module(module), cls), dict(kwargs or {})))
        except (ImportError, AttributeError, ValueError) as exc:
            raise ConfigError(f"env_wrapper {name!r} cannot be imported ({exc})") from None
    return out


def _wrap(env: Any, spec: Any) -> tuple[Any, list[Any], list[Any]]:
    """``env`` in the zoo wrappers; (outermost, observation wrappers inner to outer, action
    wrappers outer to inner). Only wrappers that map one observation or one action without
    keeping state (Gymnasium's ObservationWrapper / ActionWrapper with their own ``step``
    and ``reset``: ``RescaleAction``, ``ClipAction``, ``FlattenObservation``, ...) and reward
    wrappers (a policy never sees rewards) are taken; any other is refused."""
    obs_w, act_w = [], []
    for cls, kwargs in _wrapper_specs(spec):
        try:
            with warnings.catch_warnings():  # e.g. RescaleAction's float64 bounds as float32
                warnings.simplefilter("ignore", UserWarning)
                env = cls(env, **kwargs)
        except Exception as exc:  # noqa: BLE001  (any wrapper's own complaint, named)
            raise ConfigError(f"env_wrapper {cls.__name__}{kwargs or ''} cannot wrap the env: "
                              f"{type(exc).__name__}: {exc}") from None
        stateless = not isinstance(env, gym.wrappers.NormalizeObservation)  # running stats
        if isinstance(env, gym.ObservationWrapper) and cls.step is gym.ObservationWrapper.step \
                and cls.reset is gym.ObservationWrapper.reset and stateless:
            obs_w.append(env)
        elif isinstance(env, gym.ActionWrapper) and cls.step is gym.ActionWrapper.step \
                and cls.reset is gym.Wrapper.reset:
            act_w.insert(0, env)
        elif not isinstance(env, gym.RewardWrapper):
            raise ConfigError(f"env_wrapper {cls.__module__}.{cls.__name__} keeps state or "
                              "changes more than one observation or action: a policy cannot "
                              "redo it per step (evaluate it with rl_zoo3.enjoy)")
    return env, obs_w, act_w


def _box(space: Any) -> str:
    return f"Box(shape {tuple(space.shape)})" if hasattr(space, "shape") else repr(space)


def check_spaces(what: str, kind: str, trained: Any, given: Any, env_name: str) -> None:
    """ConfigError unless the model's ``kind`` space (``observations`` or ``actions``)
    ``trained`` is the environment's ``given``."""
    hint = "pass the env id it was trained on (--env)"
    if not isinstance(trained, gym.spaces.Box) or not isinstance(given, gym.spaces.Box):
        if trained != given:
            raise ConfigError(f"{what} was trained on {kind} {trained}, but {env_name} has "
                              f"{given}: {hint}")
        return
    if trained.shape != given.shape:
        raise ConfigError(f"{what} was trained on {kind} of {_box(trained)}, but {env_name} "
                          f"has {_box(given)}: {hint}")
    if not (np.allclose(trained.low, given.low) and np.allclose(trained.high, given.high)):
        raise ConfigError(f"{what} was trained on {kind} of {_box(trained)} with bounds low "
                          f"{trained.low.tolist()}, high {trained.high.tolist()}, but {env_name}'s "
                          f"are {given.low.tolist()}, {given.high.tolist()}: {hint}")


class SB3Policy:
    """A Stable-Baselines3 model as a :class:`~agents.policy.Policy` on ``env``'s observations.

    ``predict(obs)`` (single (d,) or batched (n, d)): the observation wrappers (per row), the
    VecNormalize observation statistics, the actor (float64; deterministic) or the model's
    own ``predict`` (stochastic, or an actor :func:`saved_mlp` cannot rebuild), SB3's
    post-processing onto the model's action space, then the action wrappers (per row).
    ``reset`` does nothing (the model has no state). ``env_id``, ``env_kwargs``: its env.
    """

    def __init__(self, model_file: Path, env: Any, env_id: str | None,
                 env_kwargs: Mapping[str, Any] | None = None, vecnormalize_file: Path | None = None,
                 env_wrapper: Any = None, algo: str | None = None, name: str | None = None):
        from agents.learning.loader import saved_mlp  # noqa: PLC0415

        self.model_file = Path(model_file)
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs or {})
        from stable_baselines3.common.save_util import load_from_zip_file  # noqa: PLC0415

        name = name or str(model_file)
        try:
            found = saved_mlp(self.model_file)
            data = found[2] if found else load_from_zip_file(self.model_file, device="cpu",
                                                              print_system_info=False)[0]
            data["observation_space"], data["action_space"]  # noqa: B018  (both must be there)
        except Exception as exc:  # noqa: BLE001  (a zip SB3 cannot read, whatever the cause)
            raise ConfigError(f"policy {name!r} is not a Stable-Baselines3 model file "
                              f"({type(exc).__name__}: {exc})") from None
        self.actor, self.squash = (found[0], found[1]) if found else (None, False)
        self.observation_space, self.action_space = data["observation_space"], data["action_space"]
        self.algo = algo or _algo_of(data)
        self._model = None
        outer, self.obs_wrappers, self.action_wrappers = _wrap(env, env_wrapper)
        env_name = f"the env {env_id!r}" if env_id else "the environment"
        check_spaces(f"policy {name!r}", "observations", self.observation_space,
                     outer.observation_space, env_name)
        check_spaces(f"policy {name!r}", "actions", self.action_space, outer.action_space,
                     env_name)
        self.vecnormalize = None
        self.vecnormalize_file = vecnormalize_file
        if vecnormalize_file is not None:
            with Path(vecnormalize_file).open("rb") as fh:
                self.vecnormalize = pickle.load(fh)  # a VecNormalize without its venv: stats only
            shape = np.shape(getattr(getattr(self.vecnormalize, "obs_rms", None), "mean", None))
            if shape != self.observation_space.shape:
                raise ConfigError(f"{vecnormalize_file} holds statistics of shape {shape}, not "
                                  f"the model's observation shape {self.observation_space.shape}")

    @property
    def model(self) -> Any:
        """The SB3 model, loaded on first use (stochastic actions, other architectures)."""
        if self._model is None:
            self._model = _algo_class(self.algo).load(self.model_file, device="cpu")
        return self._model

    def reset(self, seed: int | None = None) -> None:
        """Stateless (an SB3 MLP policy)."""

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The network's input for observations ``obs`` (n, d) of the env."""
        obs = np.asarray(_rowwise(obs, [w.observation for w in self.obs_wrappers]), dtype=np.float32)
        if self.vecnormalize is not None and self.vecnormalize.norm_obs:
            obs = self.vecnormalize.normalize_obs(obs)
        return np.asarray(obs, dtype=np.float32)  # what SB3 feeds its float32 network

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        single = obs.shape == self.observation_space.shape
        obs2 = obs.reshape(1, -1) if single else obs
        feat = self.features(obs2)
        if deterministic and self.actor is not None:
            a = self.actor(feat)
            box = self.action_space
            if isinstance(box, gym.spaces.Box):  # SB3's predict post-processing
                a = (box.low + 0.5 * (a + 1.0) * (box.high - box.low) if self.squash
                     else np.clip(a, box.low, box.high))
        else:
            a, _ = self.model.predict(feat, deterministic=deterministic)
        a = np.asarray(a).reshape(feat.shape[0], *self.action_space.shape)
        a = np.asarray(_rowwise(a, [w.action for w in self.action_wrappers]), dtype=np.float32)
        return (a[0] if single else a), state


def _algo_of(data: Mapping[str, Any]) -> str:
    """The algorithm of a zip: its policy class's module (``stable_baselines3.sac.policies``),
    or for the shared actor-critic policy PPO where it saved a ``clip_range``, else A2C."""
    parts = getattr(data.get("policy_class"), "__module__", "").split(".")
    if len(parts) > 2 and parts[1] != "common":
        return parts[1]
    return "ppo" if "clip_range" in data else "a2c"


def _algo_class(algo: str) -> type:
    for module in ("stable_baselines3", "sb3_contrib"):
        try:
            return getattr(importlib.import_module(module), algo.upper())
        except (ImportError, AttributeError):
            continue
    raise ConfigError(f"algorithm {algo!r} is neither in stable_baselines3 nor sb3_contrib")


def load_sb3_policy(path: str | Path, env: Any, zoo: bool = False,
                    env_id: str | None = None) -> SB3Policy:
    """An rl_zoo3 run (``zoo``; the folder or one of its zips) or a bare SB3 zip as an
    :class:`SB3Policy` acting in ``env``.

    A bare zip acts on ``env``'s observations as they are (plus a ``vecnormalize.pkl``
    beside it); its env id is ``env_id`` (default: ``env``'s registered id, if any).

    Raises:
        ConfigError: see :func:`read_zoo_folder`; a model whose observation or action space
            is not ``env``'s.
    """
    path = Path(path)
    if zoo:
        run = read_zoo_folder(path, env_id=env_id)
        return SB3Policy(run.model_file, env, run.env_id, run.env_kwargs, run.vecnormalize_file,
                         run.env_wrapper, run.algo, name=str(path))
    if not path.is_file():
        raise ConfigError(f"policy {str(path)!r}: no such SB3 zip")
    spec = getattr(getattr(env, "unwrapped", env), "spec", None)
    env_id = env_id or getattr(spec, "id", None)
    vn = path.parent / "vecnormalize.pkl"
    return SB3Policy(path, env, env_id, None, vn if vn.is_file() else None, name=str(path))


def _rowwise(batch: np.ndarray, maps: list[Any]) -> np.ndarray:
    """``batch`` with the single-env wrapper maps applied in order to each row (a wrapper's
    ``observation``/``action`` takes one env's value, as rl_zoo3 builds them)."""
    if not maps:
        return batch
    rows = []
    for row in batch:
        for f in maps:
            row = f(row)
        rows.append(np.asarray(row))
    return np.stack(rows)
