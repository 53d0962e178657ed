"""The terms of a control step, written once for the single and the vector env.

Pure functions on floats (:class:`~predef_env.env.QuantizedElectromechEnv`) and on (N,)
arrays (:class:`~predef_env.vector.QuantizedElectromechVectorEnv`), so both envs compute
the same numbers (floats take plain-float paths: numpy on a scalar costs microseconds):
:func:`scalar_action` and :func:`out_of_bounds` (the single env's action and divergence
check), :func:`task_reward` (the default reward), :func:`worst_step_cost` and
:func:`end_penalty` (what ending an episode costs), :func:`observation_names` and
:func:`observation_entries` (the observation layout; :func:`noisy_state` and
:func:`clip_entries` for the single env), :func:`step_info` (the ``info`` keys),
:func:`load_disturbance` (d on x2) and :func:`episode_constants` / :func:`max_q_factor`
(per-episode constants of the true plant). Units as in :mod:`predef_env.env`: t in s, e in
rad, u and Q(u) in rad/s^3, d in rad/s^2.

End penalties (charged on the step that ends an episode early; a step that diverges beyond
a limit pays the divergence penalty only):

===================================  ================================  ===================
key                                  charged when                      default (RL ids)
===================================  ================================  ===================
``reward.divergence_penalty``        the state diverges (on top of     100 ("remaining")
                                     the clipped tracking cost)
``constraints.termination_penalty``  constraint_mode "terminate" and   110 ("remaining")
                                     a value beyond its hard limit
===================================  ================================  ===================

Each is a number >= 0 or ``"remaining"``: (steps left to ``t_final``) x
:func:`worst_step_cost` (the most a continued step can cost: 1.11 on RL-v0, 1.38 on
Robust), gym-electric-motor's "worst reward for the rest of the horizon": no policy raises
its return, discounted or not, by ending an episode early.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from predef_env.config import REMAINING
from predef_env.env_config import RewardConfig

__all__ = ["scalar_action", "out_of_bounds", "task_reward", "worst_step_cost", "end_penalty",
           "observation_names", "observation_entries", "noisy_state", "clip_entries", "step_info",
           "load_disturbance", "episode_constants", "max_q_factor"]


def scalar_action(action) -> float:
    """The single env's action as a float: ``action`` of shape (1,); ValueError unless finite."""
    if type(action) is np.ndarray and action.shape == (1,):  # the common case: no copy
        u = float(action[0])
    else:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,):
            raise ValueError(f"action must have shape (1,), got {np.shape(action)}")
        u = float(a[0])
    if not math.isfinite(u):
        raise ValueError(f"action must be finite, got {u!r}")
    return u


def out_of_bounds(x, bounds) -> bool:
    """Whether a state (floats) is non-finite or beyond its divergence bounds (|x_i| > b_i)."""
    for v, b in zip(x, bounds):
        if not (math.isfinite(v) and abs(v) <= b):
            return True
    return False


def task_reward(e, u, t, diverged, rc: RewardConfig, predefined_time: float, divergence_cost):
    """The default reward, written once for floats and arrays (single and vector env).

    ``-w_e min(e^2, e_clip^2) - w_u min((u/u_s)^2, 1e2) + w_b 1[t >= T_j, |e| <= band]``, or
    ``-w_e e_clip^2 - divergence_cost`` on the step that diverges (``rc.divergence_penalty``
    resolved by :func:`end_penalty`: a float, or an (N,) array). e in rad, u in rad/s^3, t in s.
    """
    if isinstance(e, float):  # the single env: plain floats, the same operations (~20x faster)
        if diverged:
            return -rc.tracking_weight * rc.error_clip**2 - divergence_cost
        bonus = rc.band_bonus if t >= predefined_time - 1e-9 and abs(e) <= rc.band else 0.0
        return (-rc.tracking_weight * min(e * e, rc.error_clip**2)
                - rc.effort_weight * min((u / rc.effort_scale) ** 2, 1e2) + bonus)
    with np.errstate(invalid="ignore", over="ignore"):
        r = (-rc.tracking_weight * np.minimum(e * e, rc.error_clip**2)
             - rc.effort_weight * np.minimum((u / rc.effort_scale) ** 2, 1e2)
             + rc.band_bonus * ((t >= predefined_time - 1e-9) & (np.abs(e) <= rc.band)))
    return np.where(diverged, -rc.tracking_weight * rc.error_clip**2 - divergence_cost, r)


def worst_step_cost(rc: RewardConfig, u_bound: float, constraint_penalty: float) -> float:
    """The most a step that does not end the episode can cost: -(the lowest such reward).

    ``w_e e_clip^2 + w_u min((u_bound/u_s)^2, 1e2) + constraint_penalty``: the clipped
    tracking cost, the effort cost at the largest input the env can apply (``u_bound``,
    rad/s^3: u_max, or under ``supply_fraction`` the supply over the smallest M L of the
    randomisation box) and the constraint monitor's per-step penalty at degree 1 (0 with
    ``constraint_mode="off"``). 1 + 0.01 + 0.1 = 1.11 on RL-v0.
    """
    effort = rc.effort_weight * min((u_bound / rc.effort_scale) ** 2, 1e2)
    return rc.tracking_weight * rc.error_clip**2 + effort + constraint_penalty


def end_penalty(setting, steps_left, worst_cost: float):
    """The penalty of an end-of-episode setting on a step that ends the episode early.

    ``setting``: a number (returned as it is) or ``"remaining"``: ``steps_left * worst_cost``
    (the steps left to ``t_final``, an int or an (N,) array, times :func:`worst_step_cost`),
    gym-electric-motor's "worst reward for the rest of the horizon". A continued episode
    loses at most ``worst_cost`` per step, so under "remaining" no policy gains by ending
    early.
    """
    if setting == REMAINING:
        return steps_left * worst_cost
    return setting


def observation_names(m: int) -> list[str]:
    """Names of the 2m+4 observation entries in layout order (keys of ``env.obs_index``)."""
    states = [f"x{i + 1}" for i in range(m)]
    return states + [f"yr{k}" for k in range(m + 1)] + ["e", "t_over_T", "q"]


def observation_entries(x, yr, t_over_T, q) -> list:
    """The observation entries in layout order (``obs_index``), for floats or arrays.

    ``[x_1..x_m, y_r..y_r^(m), x_1 - y_r, t/T_j, Q(u)]``: x (m entries, rad, rad/s, rad/s^2),
    yr (m+1 entries, rad/s^k), t_over_T (1), q (rad/s^3). Each entry is a float (single env)
    or an (n,) array (vector env, x and yr given as sequences of columns).
    """
    return [*x, *yr, x[0] - yr[0], t_over_T, q]


def noisy_state(x, noise_std, rng: np.random.Generator) -> list[float]:
    """x plus measurement noise N(0, s_i^2) on the states with s_i > 0 (floats; one draw per
    noisy state, in state order, as that many ``rng.normal()`` calls)."""
    z = iter(rng.normal(size=sum(1 for s in noise_std if s)).tolist())
    return [v + s * next(z) if s else v for v, s in zip(x, noise_std)]


def clip_entries(entries, high) -> list[float]:
    """Observation entries (floats) inside [-high, high], NaN as 0. Cast to float32 after,
    they equal ``np.clip(np.nan_to_num(float32(entries), nan=0), -high, high)`` for a float32
    ``high`` (given as floats: rounding to float32 is monotone and keeps high)."""
    return [0.0 if v != v else (h if v > h else (-h if v < -h else v))
            for v, h in zip(entries, high)]


def step_info(t, u, q, e, yr, switches, diverged, clipped) -> dict[str, Any]:
    """The ``info`` dict (keys in the module docstring), for floats or (n,) arrays.

    t (s), u (applied action after clipping, rad/s^3), q (Q(u), rad/s^3), e (y - y_r, rad),
    yr (y_r, rad), switches (quantizer level changes so far), diverged, clipped (flags).
    """
    return {"t": t, "u": u, "q": q, "e": e, "yr": yr, "quantizer_switches": switches,
            "diverged": diverged, "action_clipped": clipped}


def load_disturbance(k, dt: float, bias: float, amplitude: float, omega: float, phase,
                     sin=math.sin):
    """Load disturbance d (rad/s^2 on x_2) held over the period that starts at t = k dt.

    ``bias + amplitude sin(omega k dt + phase)``; k an int or an array of step counts, phase in
    rad (float or array); pass ``sin=np.sin`` for arrays.
    """
    return bias + amplitude * sin(omega * k * dt + phase)


def episode_constants(params, v0_max: float | None, u_max: float, supply_fraction: bool):
    """Per-episode constants of the true plant, for floats or (n,) arrays of parameters.

    Returns (M, L, u per unit action, q observation factor): M and L of the
    :class:`~predef_env.plant.ElectromechParams` ``params`` (NaN for None; the constraint
    monitor's I = M x3), and with ``supply_fraction`` u = a v0_max/(M L) per unit action and
    the factor u_max/(that) of the q entry (else 1 and 1).
    """
    M, L = (math.nan, math.nan) if params is None else (params.M, params.L)
    u_per_a = v0_max / (M * L) if supply_fraction else 1.0
    return M, L, u_per_a, (u_max / u_per_a if supply_fraction else 1.0)


def max_q_factor(nominal, f: float) -> float:
    """Largest q observation factor of :func:`episode_constants` over the randomisation box.

    ``nominal``: the nominal :class:`~predef_env.plant.ElectromechParams`, f the relative
    half-width of ``param_randomization`` (1 without it). Used with ``supply_fraction``.
    M L is monotone in each parameter (increasing in J, m, M0, L0, R0, L; decreasing in Kt),
    so its minimum over the box is at one corner.
    """
    if not f:
        return 1.0
    lo = nominal.replace(**{k: getattr(nominal, k) * ((1.0 + f) if k == "Kt" else (1.0 - f))
                            for k in ("J", "m", "M0", "L0", "R0", "L", "Kt")})
    return (nominal.M * nominal.L) / (lo.M * lo.L)
