"""Fine-tuning: start a run's networks and observation statistics from a finished run
(the train config's ``init_from: {run: DIR, which: best|final}``)."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.learning.config import InitFrom, run_files
from predef_env.config import ConfigError, load_yaml

__all__ = ["init_from_run"]


def init_from_run(model: Any, venv: Any, spec: InitFrom, algo: str, residual: bool,
                  features: Sequence[str]) -> None:
    """Load the networks of the run ``spec.run`` into ``model`` and its VecNormalize statistics
    into ``venv``.

    ``best_model.zip`` or ``model.zip`` (``spec.which``) goes in through SB3's
    ``set_parameters`` (weights and optimiser state); its observation (and return) statistics
    replace ``venv``'s, which keeps updating them. The new config's hyperparameters (learning
    rate, ...) apply from the first update.

    Args:
        model: the new run's model.
        venv: its VecNormalize.
        spec: the run directory and which model.
        algo, residual: the new run's algorithm and kind; the run must match.
        features: the new run's observation entries; the run must have the same.

    Raises:
        ConfigError: the run is of another algorithm, kind or features.
    """
    import pickle

    run = Path(spec.run)
    resolved = load_yaml(run / "resolved_config.yaml")
    if resolved.get("algo") != algo or bool(resolved.get("residual_agent")) != residual:
        raise ConfigError(f"init_from.run {run} is a {resolved.get('algo')} "
                          f"{'residual' if resolved.get('residual_agent') else 'from-scratch'} run; "
                          f"this one is {algo} {'residual' if residual else 'from scratch'}")
    if list(resolved.get("features", [])) != list(features):
        raise ConfigError(f"init_from.run {run} was trained on features {resolved.get('features')}, "
                          f"this run's are {list(features)} (obs_exclude / include_base_action_in_obs)")
    model_file, vn_file = run_files(run, spec.which)
    model.set_parameters(str(model_file), exact_match=True, device=model.device)
    if vn_file.is_file():
        with vn_file.open("rb") as fh:
            saved = pickle.load(fh)
        venv.obs_rms = copy.deepcopy(saved.obs_rms)
        venv.ret_rms = copy.deepcopy(saved.ret_rms)
