"""The one interface every controller in the project follows, and the policy specs that name one.

Every policy (the paper's analytic controller, the classical baselines, trained models)
follows :class:`Policy`, so the evaluation harness runs them all the same way:
``reset(seed)`` at the start of each episode, then ``predict(obs)`` once per control period.
The ``predict`` signature is Stable-Baselines3's ``BaseAlgorithm.predict``, so an SB3 model
fits once a thin adapter adds a (no-op) ``reset``. Unlike SB3 (whose default is
``deterministic=False``), this project evaluates with ``deterministic=True`` by default.

:func:`load_policy` is the one place that turns a POLICY spec into a Policy; a spec is,
optionally prefixed by a label (``LABEL=SPEC``, see :func:`policy_label`):

* ``analytic``: the run config's controller (``controller`` and ``controller_overrides``);
* ``zero``: 0 V in every step (:class:`agents.control.task_adapter.ZeroVoltagePolicy`; the 0
  of :func:`predef_env.normalized_score`);
* the name of a shipped controller config (``paper``, ``tuned``, ``classical``, ``pid``,
  ``oracle``, ...: every ``configs/controller/<name>.yaml``, found the way ``--config``
  finds a name, from any directory);
* ``best:<task>``: the best learned policy of a task (``results/rl/best/<task>/`` of the
  project checkout; ``<task>`` with or without ``predef_env/``);
* a controller YAML (any ``kind`` of :data:`agents.control.CONTROLLER_KINDS`), or a run
  config YAML (then its controller is used, on the evaluated run config's environment);
* a run directory of ``predef train`` (``resolved_config.yaml``, ``model.zip``,
  ``vecnormalize.pkl``; or one of its ``model.zip`` / ``best_model.zip``);
* an rl_zoo3 run folder (``logs/ALGO/ENV_N/`` with ``ENV_N/ENV/config.yml`` and
  ``args.yml``) or a Stable-Baselines3 ``.zip`` with the env id it was trained on
  (``env_id=``, ``--env``): :mod:`agents.learning.zoo`.

Learned policies take the observations of the environment they act in exactly as it emits
them (``gym.make(policy.env_id)``: scaled on the RL ids) and apply the preprocessing they
were trained with inside ``predict``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from agents.control.task_adapter import ZeroVoltagePolicy
from agents.paths import PROJECT_ROOT, resolve_config, shipped_configs
from agents.run_config import RunConfig, load_run_config, make_controller, make_env
from predef_env.config import ConfigError, load_yaml

__all__ = ["Policy", "PolicySource", "load_policy", "policy_label", "split_label",
           "resolve_policy", "policy_run_config", "policy_names", "policy_help", "best_tasks",
           "task_run_config", "LEARNED_KINDS"]

# where ``best:<task>`` looks (``predef report --best`` writes it)
BEST_DIR = Path("results") / "rl" / "best"
# spec kinds that are trained models (loaded through agents.learning, batched by default)
LEARNED_KINDS = frozenset({"run", "zoo", "zip"})
_KEYWORDS = ("analytic", "zero")


@runtime_checkable
class Policy(Protocol):
    """A controller that maps observations to actions, possibly with internal state."""

    def reset(self, seed: int | None = None) -> None:
        """Return the internal state to its initial value (start of an episode).

        Args:
            seed: seeds any randomness of the policy; deterministic policies ignore it.
        """
        ...

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action for ``observation``, with Stable-Baselines3's ``predict`` signature.

        Args:
            observation: shape (obs_dim,) or (n_envs, obs_dim).
            state: the recurrent state returned by the previous call (None at first).
            episode_start: (n_envs,) flags of environments whose episode has just begun, so
                a stateful policy can reset those rows.
            deterministic: the mean action (stochastic policies sample otherwise).

        Returns:
            ``(action, state)`` as SB3 does: ``action`` of shape (act_dim,) or
            (n_envs, act_dim); ``state`` to pass back in next time (None for policies
            without one).
        """
        ...


@dataclasses.dataclass(frozen=True)
class PolicySource:
    """What a policy spec names (:func:`resolve_policy`).

    Attributes:
        kind: ``analytic``, ``zero``, ``controller`` (a controller or run config YAML),
            ``run`` (a ``predef train`` run directory), ``zoo`` (an rl_zoo3 run folder) or
            ``zip`` (a Stable-Baselines3 model file).
        path: the file or folder (None for ``analytic`` and ``zero``).
        which: for ``run``: ``final`` (model.zip) or ``best`` (best_model.zip).
    """

    kind: str
    path: Path | None = None
    which: str = "final"

    @property
    def learned(self) -> bool:
        return self.kind in LEARNED_KINDS


def split_label(spec: str) -> tuple[str | None, str]:
    """``"LABEL=SPEC"`` -> (LABEL, SPEC); a spec without ``=`` before any ``/`` has no label."""
    head, sep, tail = str(spec).partition("=")
    if sep and head and "/" not in head and tail:
        return head, tail
    return None, str(spec)


def policy_label(spec: str) -> str:
    """The name a policy spec gets in tables: its label, the keyword or name, ``best-<task>``,
    or the file/dir stem."""
    label, spec = split_label(spec)
    if label:
        return label
    if spec.startswith("best:"):  # no ':' in a label: compare makes a folder of it
        return "best-" + spec[len("best:"):].split("/")[-1]
    path = Path(spec)
    return path.stem if path.suffix in (".yaml", ".yml", ".zip") else path.name or spec


def best_tasks() -> list[str]:
    """The tasks with a stored best learned policy (folders of ``results/rl/best/``)."""
    folder = PROJECT_ROOT / BEST_DIR
    return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def policy_names() -> list[str]:
    """Every name a policy spec can be: the keywords, each shipped controller config
    (``configs/controller/<name>.yaml``, so a new kind with a shipped file is a name at
    once) and ``best:<task>`` for each stored task."""
    return [*_KEYWORDS, *shipped_configs("controller"), *(f"best:{t}" for t in best_tasks())]


def policy_help() -> str:
    """The ``--policy`` help text: the names, then the other forms a spec takes."""
    names = [*shipped_configs("controller"), *_KEYWORDS, "best:<task>"]
    return ("|".join(names) + " | controller or run config YAML | predef train run dir | "
            "rl_zoo3 run folder | SB3 .zip (with --env); optionally LABEL=SPEC")


def _unknown(text: str) -> ConfigError:
    return ConfigError(
        f"policy {text!r} not found: expected a name ({', '.join(policy_names())}), a "
        "controller or run config YAML, a predef train run directory, an rl_zoo3 run folder "
        "or an SB3 .zip (with the env id it was trained on)")


def _best(task: str) -> PolicySource:
    name = task.split("/")[-1]
    folder = PROJECT_ROOT / BEST_DIR / name
    if not name or not (folder / "resolved_config.yaml").is_file():
        tasks = best_tasks()
        where = (f"one of {tasks}" if tasks else
                 f"none stored: {BEST_DIR.as_posix()}/ is part of the project checkout")
        raise ConfigError(f"policy 'best:{task}': no best learned policy of that task "
                          f"(tasks: {where})")
    return PolicySource("run", folder)


def _existing(text: str) -> Path | None:
    """The file or folder ``text`` names: as given (absolute or from the current directory),
    else relative to the project checkout; None if neither exists."""
    path = Path(text).expanduser()
    for c in ([path] if path.is_absolute() else [path, PROJECT_ROOT / path]):
        if c.exists():
            return c.resolve()
    return None


def resolve_policy(spec: str) -> PolicySource:
    """What a policy spec names (see the module docstring); ConfigError if nothing.

    The check is by layout only (which files a folder holds); the model is loaded by
    :func:`load_policy`. Raises ConfigError naming the spec and, for an unknown name, every
    name there is.
    """
    _, text = split_label(spec)
    if text in _KEYWORDS:
        return PolicySource(text)
    if text.startswith("best:"):
        return _best(text[len("best:"):])
    path = _existing(text)
    if path is None:
        if Path(text).suffix in (".yaml", ".yml") or text.startswith("configs/") or (
                len(Path(text).parts) == 1 and text in shipped_configs("controller")):
            return PolicySource("controller", resolve_config(
                text, "controller", what=f"policy {text!r}: controller config"))
        raise _unknown(text)
    if path.is_dir():
        if (path / "resolved_config.yaml").is_file():
            return PolicySource("run", path)
        from agents.learning.zoo import is_zoo_folder  # noqa: PLC0415  (no SB3 at import)

        if is_zoo_folder(path):
            return PolicySource("zoo", path)
        raise ConfigError(
            f"policy {text!r} is a folder without a model: expected resolved_config.yaml "
            "(a predef train run) or an rl_zoo3 run folder (ENV/config.yml and ENV/args.yml)")
    if path.suffix == ".zip":
        from agents.learning.zoo import is_zoo_folder  # noqa: PLC0415

        if is_zoo_folder(path.parent):  # a model of an rl_zoo3 run: with its config
            return PolicySource("zoo", path)
        if (path.parent / "resolved_config.yaml").is_file() and path.name in (
                "model.zip", "best_model.zip"):
            return PolicySource("run", path.parent, "best" if path.name == "best_model.zip"
                                else "final")
        return PolicySource("zip", path)
    if path.suffix in (".yaml", ".yml"):
        return PolicySource("controller", path)
    raise ConfigError(f"policy {text!r} is neither a controller YAML, a model directory nor "
                      "an SB3 .zip")


def task_run_config(env_id: str) -> RunConfig:
    """The run config of a registered id: its shipped ``configs/tasks/<name>.yaml`` where
    there is one (band, seed), else ``RunConfig(env_id=env_id)``."""
    name = env_id.split("/")[-1]
    if name in shipped_configs("task"):
        cfg = load_run_config(resolve_config(name, "task"))
        if cfg.env_id == env_id:
            return cfg
    return RunConfig(env_id=env_id)


def policy_run_config(spec: str, env_id: str | None = None) -> tuple[RunConfig, str | None] | None:
    """The run config (and the path saved files record) a spec brings, or None.

    A ``predef train`` run: the config it was trained on with its evaluation settings
    (:func:`agents.learning.loader.model_run_config`); an rl_zoo3 folder: its env id's
    with its ``env_kwargs`` (:func:`agents.learning.zoo.read_zoo_folder`); otherwise ``env_id``'s
    (:func:`task_run_config`), None without one.
    """
    src = resolve_policy(spec)
    if src.kind == "run":
        from agents.learning.loader import model_run_config  # noqa: PLC0415

        run, path = model_run_config(src.path), str(src.path / "resolved_config.yaml")
    elif src.kind == "zoo":  # its id's task config with the run's env_kwargs
        from agents.learning.zoo import read_zoo_folder  # noqa: PLC0415

        zoo = read_zoo_folder(src.path)
        run, path = task_run_config(zoo.env_id).with_overrides(env=zoo.env_kwargs), None
    elif env_id is not None:
        return task_run_config(env_id), None
    else:
        return None
    if env_id is not None and run.env_id != env_id:
        raise ConfigError(f"policy {spec!r} was trained on {run.env_id!r}, not on the env "
                          f"{env_id!r} given")
    return run, path


def load_policy(spec: str, run_cfg: RunConfig | None = None, env: Any = None, *,
                env_id: str | None = None) -> Any:
    """Resolve a POLICY spec (see the module docstring) to a Policy.

    Args:
        spec: the policy spec.
        run_cfg: the evaluated run config (``analytic`` uses its controller and
            ``controller_overrides``; a controller YAML or name is used as written; a run
            config YAML brings its own controller and overrides).
        env: the environment the policy acts in (its observations in, its actions out).
            None: ``make_env(run_cfg)``, else the spec's own environment
            (:func:`policy_run_config`: a trained model's, ``env_id``'s).
        env_id: the registered id a bare SB3 zip was trained on (and, for other specs
            without their own environment, the id to act in).

    Returns:
        A :class:`Policy` on ``env``'s observations. Learned policies also carry ``env_id``
        (None for a custom environment) and ``env_kwargs`` (the settings on top of the id
        they act in), so ``gym.make(policy.env_id, **policy.env_kwargs)`` is their env.

    Raises:
        ConfigError: a spec that names nothing usable, a model for another observation
            space, or no environment to act in.
    """
    src = resolve_policy(spec)
    if env is None:
        if run_cfg is None:
            found = policy_run_config(spec, env_id)
            if found is None:
                raise ConfigError(f"policy {spec!r} needs an environment: pass env, run_cfg or "
                                  "env_id (the registered id, --env)")
            run_cfg = found[0]
        env = make_env(run_cfg)
    if src.kind == "analytic":
        if run_cfg is None:
            raise ConfigError("policy 'analytic' is the run config's controller: pass run_cfg")
        return make_controller(run_cfg, env)
    if src.kind == "zero":
        return ZeroVoltagePolicy()
    if src.learned:
        try:  # lazy: pulls in SB3
            from agents.learning.loader import load_run_policy  # noqa: PLC0415
            from agents.learning.zoo import load_sb3_policy  # noqa: PLC0415
        except ImportError as exc:
            raise ConfigError(f"policy {spec!r} is a trained model, which needs "
                              f"Stable-Baselines3: pip install \"predef-env[rl]\" ({exc})") from exc
        if src.kind == "run":
            return load_run_policy(src.path, env, src.which)
        return load_sb3_policy(src.path, env, zoo=src.kind == "zoo", env_id=env_id or (
            run_cfg.env_id if run_cfg is not None else None))
    data = load_yaml(src.path)
    if "controller" in data and ("env" in data or "controller_overrides" in data):
        # a run config: use its controller (and overrides) on the evaluated environment
        return make_controller(load_run_config(src.path), env)
    # a controller config: the evaluated run's overrides do not apply to another controller
    base = run_cfg if run_cfg is not None else RunConfig()
    return make_controller(dataclasses.replace(base, controller_overrides={}), env,
                           spec=str(src.path))
