"""Physical limits of the drive: a constraint monitor in SI units, as in gym-electric-motor.

Three constraints, each a pure function of floats or (N,) arrays, so the single env
(:mod:`predef_env.env`) and the vector env (:mod:`predef_env.vector`) run the same code:

============  ===========================  =========  ======================================
name          value                        unit       default hard limit (source)
============  ===========================  =========  ======================================
``current``   I = M x3 (armature current)  A          4.8 A = 24 V / 5 Ohm: the stall current
                                                      the 24 V supply drives through the
                                                      armature resistance R of Table 1
``voltage``   v0 = u M L (commanded        V          24 V: the supply of
              armature voltage, after the             ``configs/train/dawson1994_v24.yaml``
              env's action clip)
``speed``     x2 = q' (link = motor speed, rad/s      26.7 rad/s = 24 V / K_B (K_B = 0.9
              direct drive)                           V s/rad): the no-load speed at the supply
============  ===========================  =========  ======================================

M and L are the true plant's (per episode under parameter randomisation). The voltage is the
command before quantization: the quantizer's levels (within +-kappa of u, 2 % at rho = 0.96)
are the drive's resolution, not extra supply. The table's limits hold for both presets
(R, K_B are the same in "paper" and "dawson1994").

**Violation degree** (one per constraint, in ``info["constraint_<name>"]``):
``clip((|value| - (1 - soft_margin) limit) / (soft_margin limit), 0, 1)``: 0 inside the soft
margin, rising linearly to 1 at the hard limit (default soft_margin 0.1, i.e. from 90 % of
the limit). A non-finite value has degree 1.

**Sign rule** (one for the whole project, Optuna's): every degree is >= 0; 0 is feasible and
> 0 is violated (softly below 1, at or beyond the hard limit at 1), so degrees can be passed
straight to Optuna's ``constraints_func``. ``info["constraint_violated"]`` is True when a value
is *beyond* its hard limit (a clipped action that saturates exactly at the supply is not).

**Modes** (``constraint_mode`` of the env):

=============  ==============================================================================
``"off"``      not monitored: no constraint keys in ``info``, rewards and episodes unchanged
               (default of ``predef_env/QuantizedElectromech-v0``)
``"penalize"`` reward -= ``penalty`` * max degree, every step; episodes unchanged
``"terminate"`` as ``"penalize"``, and the step that goes beyond a hard limit is terminated
               with reward -= ``termination_penalty`` (default of the RL ids)
=============  ==============================================================================

The degrees merge by max (GEM's default merge) for the per-step penalty.

**Termination penalty** (``constraints.termination_penalty``): a number >= 0 (default 110),
or ``"remaining"`` (the RL ids): the steps left to ``t_final`` times the env's worst step
cost (:func:`predef_env.step_terms.worst_step_cost`, 1.11 on RL-v0), as gym-electric-motor's
violation reward is the worst reward for the rest of the horizon. Every step of a continued
episode costs at most that much, so with ``"remaining"`` ending an episode never raises its
return (discounted or not). A step that diverges and goes beyond a limit at once is charged
the divergence penalty only (one end, one penalty).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from predef_env.config import (
    ConfigError,
    check_choice,
    check_end_penalty,
    check_nonnegative,
    check_positive,
)

__all__ = ["ConstraintConfig", "CONSTRAINT_NAMES", "CONSTRAINT_MODES", "INFO_DTYPES", "constraint_values",
           "violation_degree", "monitor", "constrained_reward"]

CONSTRAINT_NAMES = ("current", "voltage", "speed")
CONSTRAINT_MODES = ("off", "penalize", "terminate")

#: info keys of the monitor and their dtypes (the vector env's (N,) arrays).
INFO_DTYPES = {"constraint_current": np.float64, "constraint_voltage": np.float64,
               "constraint_speed": np.float64, "constraint_violated": np.bool_}

_DEGREE_KEYS = tuple(f"constraint_{name}" for name in CONSTRAINT_NAMES)

SUPPLY_VOLTAGE = 24.0  # V (configs/train/dawson1994_v24.yaml)
_R, _K_B = 5.0, 0.9  # Ohm, V s/rad (Table 1; equal in both presets)


@dataclasses.dataclass
class ConstraintConfig:
    """Limits (SI) and penalties of the constraint monitor; see the module docstring.

    ``penalty`` is the per-step reward cost at degree 1 (default 0.1: a tenth of the RL ids'
    largest tracking cost per step); ``termination_penalty`` is charged once on the step that
    goes beyond a hard limit: a number >= 0 (default 110) or ``"remaining"`` (the RL ids; see
    the module docstring).
    """

    current_limit: float = SUPPLY_VOLTAGE / _R  # A
    voltage_limit: float = SUPPLY_VOLTAGE  # V
    speed_limit: float = SUPPLY_VOLTAGE / _K_B  # rad/s
    soft_margin: float = 0.1  # fraction of each hard limit
    penalty: float = 0.1
    termination_penalty: float | str = 110.0

    def __post_init__(self) -> None:
        for name in ("current_limit", "voltage_limit", "speed_limit"):
            setattr(self, name, check_positive(f"constraints.{name}", getattr(self, name)))
        self.soft_margin = check_positive("constraints.soft_margin", self.soft_margin)
        if self.soft_margin > 1.0:
            raise ConfigError("constraints.soft_margin must lie in (0, 1], got "
                              f"{self.soft_margin!r}")
        self.penalty = check_nonnegative("constraints.penalty", self.penalty)
        self.termination_penalty = check_end_penalty("constraints.termination_penalty",
                                                     self.termination_penalty)

    def limits(self) -> tuple[float, float, float]:
        """Hard limits in :data:`CONSTRAINT_NAMES` order (A, V, rad/s)."""
        return self.current_limit, self.voltage_limit, self.speed_limit


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`CONSTRAINT_MODES`, else ConfigError naming constraint_mode."""
    return check_choice("constraint_mode", mode, CONSTRAINT_MODES)


def constraint_values(x2, x3, u, M, L):
    """Constraint values (current A, voltage V, speed rad/s) for floats or (N,) arrays.

    x2 (rad/s), x3 = I/M (rad/s^2), u (commanded input, rad/s^3), M (kg m^2/(N m/A)) and L (H)
    of the true plant (floats or (N,) arrays).
    """
    return M * x3, u * M * L, x2


def violation_degree(value, limit: float, soft_margin: float):
    """Degree in [0, 1]: 0 up to (1 - soft_margin) limit, 1 at the limit; non-finite gives 1.

    Args:
        value: the monitored quantity, a float or an array (its magnitude is checked).
        limit: the hard limit (> 0), in the value's unit.
        soft_margin: the share of the limit below it over which the degree rises from 0 to 1.

    Returns:
        The degree, a float for a float ``value``, else an array of its shape.
    """
    if isinstance(value, float):  # the single env's path: plain floats are ~20x faster
        if not math.isfinite(value):
            return 1.0
        d = (abs(value) - (1.0 - soft_margin) * limit) / (soft_margin * limit)
        return 0.0 if d <= 0.0 else (1.0 if d >= 1.0 else d)
    with np.errstate(invalid="ignore", over="ignore"):
        d = (np.abs(value) - (1.0 - soft_margin) * limit) / (soft_margin * limit)
        return np.nan_to_num(np.clip(d, 0.0, 1.0), nan=1.0)


def monitor(x2, x3, u, M, L, cfg: ConstraintConfig) -> dict:
    """Degrees per constraint and the hard-limit flag, for floats or (N,) arrays.

    Args:
        x2: link speed (rad/s).
        x3: the third state (rad/s^2); the armature current is I = M x3.
        u: the commanded input (rad/s^3); the voltage is v0 = u M L.
        M: the plant's M (Table 1).
        L: the plant's L (Table 1).
        cfg: the limits and soft margins.

    Returns:
        ``{"constraint_current", "constraint_voltage", "constraint_speed",
        "constraint_violated"}`` (the info keys): three degrees and whether a value is beyond
        its hard limit (or non-finite).
    """
    values = constraint_values(x2, x3, u, M, L)
    out = {}
    if isinstance(values[0], float) and isinstance(values[1], float) and isinstance(x2, float):
        # The single env: Python floats and bool out (numpy scalars in are converted).
        violated = False
        for key, value, limit in zip(_DEGREE_KEYS, values, cfg.limits()):
            out[key] = float(violation_degree(value, limit, cfg.soft_margin))
            violated = violated or not abs(value) <= limit
        out["constraint_violated"] = violated
        return out
    violated = False
    with np.errstate(invalid="ignore"):
        for name, value, limit in zip(CONSTRAINT_NAMES, values, cfg.limits()):
            out[f"constraint_{name}"] = violation_degree(value, limit, cfg.soft_margin)
            violated = violated | ~(np.abs(value) <= limit)
    out["constraint_violated"] = violated
    return out


def constrained_reward(reward, terminated, info: dict, mode: str, cfg: ConstraintConfig,
                       termination_cost):
    """(reward, terminated) after the constraint penalties of ``mode`` (floats or arrays).

    ``info`` is :func:`monitor`'s output. "off" returns both unchanged; "penalize" subtracts
    ``penalty * max degree``; "terminate" does too, and where ``constraint_violated`` (and the
    step has not already ended by divergence, ``terminated``) also subtracts
    ``termination_cost`` (``cfg.termination_penalty`` resolved by
    :func:`predef_env.step_terms.end_penalty`: a float, or an (N,) array) and sets terminated.
    """
    if mode == "off":
        return reward, terminated
    degrees = (info["constraint_current"], info["constraint_voltage"], info["constraint_speed"])
    worst = (max(degrees) if isinstance(degrees[0], float)
             else np.maximum(np.maximum(degrees[0], degrees[1]), degrees[2]))
    reward = reward - cfg.penalty * worst
    if mode == "terminate":
        hit = info["constraint_violated"]
        ends = (hit and not terminated) if isinstance(hit, bool) else hit & ~terminated
        reward = reward - termination_cost * ends
        terminated = terminated | hit
    return reward, terminated
