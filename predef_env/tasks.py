"""RL-ready task ids: settings of :class:`~predef_env.env.QuantizedElectromechEnv`, and their scores.

Each RL id is the same env class with the keyword arguments below (``TASKS[id]``), so
``gym.make(id, **overrides)`` and ``gym.make_vec(id, vectorization_mode="vector_entry_point")``
accept every :class:`~predef_env.env_config.EnvConfig` field on top. The reproduction id
``predef_env/QuantizedElectromech-v0`` keeps the paper's settings.

``predef_env/QuantizedElectromechRL-v0``: the dawson1994 plant (N with L0, L = 25 mH, R/L),
the hysteresis quantizer (rho 0.96, u_min 0.99), y_r = sin t, dt 0.01 s, 40 s episodes,
x(0) ~ U(-1, 1)^3.

- action ``Box(-1, 1, (1,), float32)``: the armature voltage as a fraction of the 24 V supply
  (``action_units="supply_fraction"``, ``v0_max=24``): u = a 24 V / (M L) (14953 rad/s^3 at 1).
- observation ``normalize_obs=True`` with ``obs_scale_x`` = (pi rad, 26.7 rad/s = the speed
  limit, 74.8 rad/s^2 = the current limit 4.8 A / M): every entry O(1). The Box is
  ``divergence_bound`` = (4 pi, 2 x speed limit, 4 x current limit / M) over the scales, i.e.
  (4, 2, 4) for x: a state outside it ends the episode (``diverged``), and the constraint
  monitor ends it earlier at the speed and current limits, so every observation before
  termination lies inside (the terminal one is clipped into it).
- reward per step in [-1.01, 0.1]: ``-min(e^2, 1 rad^2) - 0.01 (v0/24 V)^2 + 0.1 1[t >= T_j,
  |e| <= 0.05 rad]``, minus the constraint penalties (:mod:`predef_env.constraints`,
  ``constraint_mode="terminate"``: 0.1 x max degree per step). An episode that ends early,
  beyond a limit or by divergence, pays for the rest of its horizon at the worst step cost
  c = 1 + 0.01 + 0.1 = 1.11 (``termination_penalty`` and ``divergence_penalty``
  ``"remaining"``: c x the steps left to 40 s; divergence also costs 1 on its own step), so
  no policy raises its return by ending early: ended after 1 s, an episode costs about
  -4400 against -2027 for the zero-voltage policy over 40 s. On the Robust id c also covers
  the larger input a unit action gives on the smallest plant of the randomisation box.
  ``gym.make(id, reward={...})`` or ``constraints={...}`` replaces that whole mapping: keep
  the ``"remaining"`` keys in it (a number is allowed, e.g. the former 110).

``predef_env/QuantizedElectromechRL-Robust-v0``: the same, plus ±30 % randomisation of the ten
Table 1 parameters per episode (the action stays a supply fraction of the true plant), measurement
noise of std (1e-3 rad, 1e-2 rad/s, 0.15 rad/s^2 ~ 0.01 A) on x and e, a load disturbance
5 sin(2 t + phi) rad/s^2 on x2 with phi ~ U[0, 2 pi) per episode (14 % of N/M), and a reference
drawn per episode from :class:`~predef_env.reference.SwitchedReference` (sines of random
amplitude 0.2-1 rad and frequency 0.2-2 rad/s, 3-component multisines, smooth steps).

:func:`normalized_score` maps an episode return to the D4RL scale: 0 for the zero-voltage
policy, 100 for the model oracle (``configs/controller/oracle.yaml``), from the reference
returns in ``predef_env/data/reference_returns.json`` (made by
``python studies/reference_returns/run.py``; seeds stored with them).
"""

from __future__ import annotations

import json
import math
from functools import cache
from importlib import resources
from typing import Any

from predef_env.config import ConfigError
from predef_env.constraints import ConstraintConfig
from predef_env.plant import make_plant

__all__ = ["RL_ENV_ID", "RL_ROBUST_ENV_ID", "TASKS", "rl_task", "normalized_score",
           "reference_returns"]

RL_ENV_ID = "predef_env/QuantizedElectromechRL-v0"
RL_ROBUST_ENV_ID = "predef_env/QuantizedElectromechRL-Robust-v0"
SUPPLY_V = 24.0


def rl_task(robust: bool = False) -> dict[str, Any]:
    """Keyword arguments of the RL id (``robust``: the Robust id); see the module docstring."""
    limits = ConstraintConfig()
    plant = make_plant("dawson1994")
    u_max = plant.u_from_voltage(SUPPLY_V)
    x3_at_current_limit = limits.current_limit / plant.params.M  # rad/s^2
    kwargs: dict[str, Any] = {
        "plant": "dawson1994",
        "quantizer": {"kind": "hysteresis", "rho": 0.96, "u_min": 0.99},
        "reference": "sine",
        "dt": 0.01,
        "t_final": 40.0,
        "predefined_time": 20.0,
        "v0_max": SUPPLY_V,
        "action_units": "supply_fraction",
        "x0_range": [1.0, 1.0, 1.0],
        "divergence_bound": [4.0 * math.pi, 2.0 * limits.speed_limit, 4.0 * x3_at_current_limit],
        "normalize_obs": True,
        "obs_scale_x": [math.pi, limits.speed_limit, x3_at_current_limit],
        "reward": {"tracking_weight": 1.0, "error_clip": 1.0, "effort_weight": 0.01,
                   "effort_scale": u_max, "band": 0.05, "band_bonus": 0.1,
                   "divergence_penalty": "remaining"},
        "constraint_mode": "terminate",
        "constraints": {"termination_penalty": "remaining"},
    }
    if robust:
        kwargs.update({
            "param_randomization": 0.3,
            "measurement_noise": [1e-3, 1e-2, 0.15],
            "load_disturbance": {"bias": 0.0, "amplitude": 5.0, "omega": 2.0, "random_phase": True},
            "reference": {"kind": "switched"},
        })
    return kwargs


TASKS: dict[str, dict[str, Any]] = {RL_ENV_ID: rl_task(False), RL_ROBUST_ENV_ID: rl_task(True)}


@cache
def reference_returns() -> dict[str, Any]:
    """The stored reference returns (``predef_env/data/reference_returns.json``).

    Returns:
        ``{"command", "convention", "tasks": {env_id: {"episodes", "master_seed", "seeds",
        "zero", "oracle"}}}``, each policy entry with its ``mean_return``.
    """
    text = resources.files("predef_env").joinpath("data/reference_returns.json").read_text()
    return json.loads(text)


def normalized_score(env_id: str, episode_return: float) -> float:
    """100 (R - R_zero) / (R_oracle - R_zero), the D4RL convention, for an RL id.

    R_zero and R_oracle are the mean episode returns of the zero-voltage policy and of the
    model oracle over the stored seeds.

    Args:
        env_id: an RL id, e.g. ``"predef_env/QuantizedElectromechRL-v0"``.
        episode_return: an undiscounted episode return on that id.

    Returns:
        The score: 0 for the zero-voltage policy, 100 for the oracle.

    Raises:
        ConfigError: ``env_id`` has no reference returns.

    Example:
        >>> round(normalized_score("predef_env/QuantizedElectromechRL-v0", -2027.3))
        0
    """
    table = reference_returns()["tasks"]
    if env_id not in table:
        raise ConfigError(f"env_id must be one of {sorted(table)} (ids with reference returns), "
                          f"got {env_id!r}")
    ref = table[env_id]
    zero, oracle = ref["zero"]["mean_return"], ref["oracle"]["mean_return"]
    return 100.0 * (float(episode_return) - zero) / (oracle - zero)
