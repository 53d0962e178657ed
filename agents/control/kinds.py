"""The one table of controller kinds, and the one function that builds a controller from it.

A controller config (``configs/controller/*.yaml`` or a mapping) names its ``kind``
(default ``predefined_time``); :func:`build_controller` looks the kind up in
:data:`CONTROLLER_KINDS` and calls that class's ``for_env(data, env)``, which validates the
config (unknown keys are a :class:`~predef_env.config.ConfigError` naming the key) and
checks it against the environment (plant order; a model-based controller warns when its
nominal plant differs from the simulated one). The rollout sets ``dt`` and ``rho`` from the
environment before (:func:`agents.run_config.make_controller`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from agents.control.backstepping import PredefinedTimeBackstepping
from agents.control.classical import ClassicalBackstepping
from agents.control.mpc import MPCController
from agents.control.oracle import DiscreteFeedbackLinearization
from agents.control.pid import CascadedPID
from agents.control.prescribed_time import PrescribedTimeTracking
from predef_env.config import ConfigError, check_choice

__all__ = ["CONTROLLER_KINDS", "DEFAULT_KIND", "build_controller"]

# kind (the YAML's ``kind`` key) -> controller class with ``for_env(data, env)``
CONTROLLER_KINDS: dict[str, type] = {
    cls.kind: cls
    for cls in (PredefinedTimeBackstepping, ClassicalBackstepping, CascadedPID,
                DiscreteFeedbackLinearization, MPCController, PrescribedTimeTracking)
}
DEFAULT_KIND = PredefinedTimeBackstepping.kind


def build_controller(spec: Mapping[str, Any] | None, env: Any = None) -> Any:
    """The controller of config mapping ``spec`` (``{"kind": ..., **params}``) for ``env``.

    Args:
        spec: the controller config; without ``kind`` it is the paper's controller.
        env: the environment it will act in (None: no checks against a plant).

    Raises:
        ConfigError: an unknown kind (naming the allowed ones) or an invalid config.
    """
    if spec is not None and not isinstance(spec, Mapping):
        raise ConfigError(f"controller config must be a mapping, got {spec!r}")
    data = dict(spec or {})
    kind = data.pop("kind", DEFAULT_KIND)
    check_choice("controller kind", kind, CONTROLLER_KINDS)
    return CONTROLLER_KINDS[kind].for_env(data, env)
