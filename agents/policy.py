"""The one interface every controller in the project follows.

Every policy (the paper's analytic controller, the classical baselines, and trained SB3
models) follows :class:`Policy`, so the evaluation harness runs them all the same way:
``reset(seed)`` at the start of each episode, then ``predict(obs)`` once per control period.
The ``predict`` signature is Stable-Baselines3's ``BaseAlgorithm.predict``, so an SB3 model
fits once a thin adapter adds a (no-op) ``reset``. Unlike SB3 (whose default is
``deterministic=False``), this project evaluates with ``deterministic=True`` by default.

:func:`load_policy` is the one place that turns a POLICY spec into a Policy for an
environment; a spec is, optionally prefixed by a label (``LABEL=SPEC``, see
:func:`policy_label`):

* ``analytic``: the run config's controller (``controller`` and ``controller_overrides``);
* ``zero``: 0 V in every step (:class:`agents.control.task_adapter.ZeroVoltagePolicy`; the 0
  of :func:`predef_env.normalized_score`);
* a controller YAML (any ``kind`` of :data:`agents.control.CONTROLLER_KINDS`), or a run
  config YAML (then its controller is used, on the evaluated run config's environment);
* a trained model directory or a residual-agent directory, loaded by
  :func:`agents.learning.loader.load_policy_dir` (which needs Stable-Baselines3), mapping
  the *raw* observation of the environment to u (rad/s^3).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from agents.control.task_adapter import ZeroVoltagePolicy
from agents.paths import resolve_config
from agents.run_config import RunConfig, load_run_config, make_controller
from predef_env.config import ConfigError, load_yaml

__all__ = ["Policy", "load_policy", "policy_label", "split_label"]


@runtime_checkable
class Policy(Protocol):
    """A controller that maps observations to actions, possibly with internal state."""

    def reset(self, seed: int | None = None) -> None:
        """Return the internal state to its initial value (start of an episode).

        ``seed`` seeds any randomness of the policy; deterministic policies ignore it.
        """
        ...

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action for ``observation`` (shape (obs_dim,) or (n_envs, obs_dim)).

        Returns ``(action, state)`` as SB3 does: ``action`` has shape (act_dim,) or
        (n_envs, act_dim); ``state`` is the recurrent state to pass back in next time (None
        for policies without one). ``episode_start`` (n_envs,) flags environments whose
        episode has just begun, so a stateful policy can reset those rows.
        """
        ...


def split_label(spec: str) -> tuple[str | None, str]:
    """``"LABEL=SPEC"`` -> (LABEL, SPEC); a spec without ``=`` before any ``/`` has no label."""
    head, sep, tail = str(spec).partition("=")
    if sep and head and "/" not in head and tail:
        return head, tail
    return None, str(spec)


def policy_label(spec: str) -> str:
    """The name a policy spec gets in tables: its label, ``analytic``, or the file/dir stem."""
    label, spec = split_label(spec)
    if label:
        return label
    if spec == "analytic":
        return "analytic"
    path = Path(spec)
    return path.stem if path.suffix in (".yaml", ".yml") else path.name or spec


def load_policy(spec: str, run_cfg: RunConfig, env: Any) -> Any:
    """Resolve a POLICY spec (see the module docstring) to a Policy for ``env``.

    ``analytic`` applies the run config's ``controller_overrides``; a controller YAML is used
    as written (the run's overrides belong to the run's own controller); a run config YAML
    brings its own controller and overrides. Every controller is matched to ``env``'s dt and
    rho by :func:`agents.run_config.make_controller`.

    Raises :class:`~predef_env.config.ConfigError` for a spec that names nothing usable.
    """
    _, spec = split_label(spec)
    if spec == "analytic":
        return make_controller(run_cfg, env)
    if spec == "zero":
        return ZeroVoltagePolicy()
    path = Path(spec)
    if path.is_dir():
        try:
            from agents.learning.loader import load_policy_dir  # noqa: PLC0415  (lazy: pulls in SB3)
        except ImportError as exc:
            raise ConfigError(
                f"policy {spec!r} is a directory (a trained model or residual agent), which "
                f"needs agents.learning.loader.load_policy_dir (Stable-Baselines3); it is not "
                f"available ({exc})") from exc
        policy = load_policy_dir(path, env)
        base = getattr(env, "unwrapped", env)
        if getattr(getattr(base, "config", None), "normalize_obs", False):
            # trained on raw observations (normalize_obs=False + VecNormalize), acting in an env
            # that scales them (the RL ids): feed it raw ones, and its residual base too
            from agents.control.task_adapter import RawObservationPolicy, TaskAdapter  # noqa: PLC0415

            if isinstance(getattr(policy, "base_policy", None), TaskAdapter):
                policy.base_policy.obs_scale = None
            policy = RawObservationPolicy(policy, env)
        return policy
    if path.suffix in (".yaml", ".yml"):
        path = resolve_config(path, "controller", what=f"policy {spec!r}: controller config")
        data = load_yaml(path)
        if "controller" in data and ("env" in data or "controller_overrides" in data):
            # a run config: use its controller (and overrides) on the evaluated environment
            other = load_run_config(path)
            return make_controller(other, env)
        # a controller config: the evaluated run's overrides do not apply to another controller
        return make_controller(dataclasses.replace(run_cfg, controller_overrides={}), env,
                               spec=str(path.resolve()))
    if path.exists():
        raise ConfigError(f"policy {spec!r} is neither a controller YAML nor a model directory")
    raise ConfigError(f"policy {spec!r} not found: expected 'analytic', a controller YAML path, or "
                      "a trained-model / residual-agent directory")
