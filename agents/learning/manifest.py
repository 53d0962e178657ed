"""What a run directory's ``resolved_config.yaml`` holds: everything needed to rebuild the
agent's inputs and outputs (:func:`agents.learning.loader.load_policy_dir` reads it).

:func:`manifest` reads the train config's source (paths made portable), the run's template
env (the raw environment of the training stack: its resolved settings, observation size and
entries) and the stack's action layer (the applied ``base_obs_scale`` or ``u_limit``), so the
file records what the training stack itself applied.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from agents.learning.config import TrainConfig, portable_paths
from agents.learning.envs import feature_names
from agents.run_config import controller_dict

__all__ = ["manifest"]


def manifest(cfg: TrainConfig, residual: bool, timesteps: int, seed: int, template: Any,
             action_layer: Any, hp: Mapping[str, Any], backend: str) -> dict[str, Any]:
    """The mapping saved as ``resolved_config.yaml``.

    Args:
        cfg: the run's train config.
        residual: a residual agent (else from scratch).
        timesteps: the budget in env steps.
        seed: the run's seed.
        template: the raw env the training stack was built on
            (:func:`~agents.learning.envs.template_env`).
        action_layer: the stack's :class:`~agents.learning.vec_envs.VecResidualAction` or
            :class:`~agents.learning.vec_envs.VecRescaleAction`
            (:func:`~agents.learning.vec_envs.action_wrapper`).
        hp: the algorithm's resolved hyperparameters (:func:`agents.learning.model.hyperparams`).
        backend: "sb3" or "sbx".

    Returns:
        The source's keys (paths portable, ``hyperparams`` left out: see
        ``hyperparams_resolved``) and the resolved ones: ``residual_agent``, ``seed``,
        ``timesteps``, ``hyperparams_resolved``, ``env_resolved``, ``run_config_resolved``,
        ``obs_dim``, ``features``, ``feature_indices``, ``eval_seeds``, ``eval_episodes``,
        ``versions``, then ``controller_resolved`` + ``residual_resolved`` (residual) or
        ``u_limit_resolved`` (from scratch), and ``backend``.
    """
    import gymnasium as gym
    import stable_baselines3
    import torch

    base = template.unwrapped
    names, keep = feature_names(cfg, base, residual)
    run = cfg.run
    out = {k: v for k, v in portable_paths(cfg.source).items() if k != "hyperparams"}
    out.update({
        "residual_agent": residual, "seed": seed, "timesteps": timesteps,
        "hyperparams_resolved": {k: (v if not isinstance(v, Mapping) else dict(v))
                                 for k, v in hp.items()},
        "env_resolved": base.resolved_config(), "run_config_resolved": {
            "env": dict(run.env), "env_id": run.env_id, "x0": run.x0, "band": run.band, "seed": run.seed},
        "obs_dim": int(base.observation_space.shape[0]), "features": names,
        "feature_indices": keep, "eval_seeds": cfg.eval.episode_seeds,
        "eval_episodes": cfg.eval.episodes,
        "versions": {"stable_baselines3": str(stable_baselines3.__version__),
                     "torch": str(torch.__version__), "gymnasium": str(gym.__version__)},
    })
    if residual:
        r = cfg.residual
        out["controller_resolved"] = controller_dict(run, cfg.controller)
        out["residual_resolved"] = {"scale": r.scale,
                                    "include_base_action_in_obs": r.include_base_action_in_obs,
                                    "base_obs_scale": action_layer.base_obs_scale,
                                    "clip_base": r.clip_base}
    else:
        out["u_limit_resolved"] = float(action_layer.u_limit)
    out["backend"] = backend
    return out
