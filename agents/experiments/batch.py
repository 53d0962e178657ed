"""N closed loops stepped as one batch: the vector environment and a batched ``predict``.

:func:`run_batch` steps N copies of a run config's closed loop from start states x0 (N, m)
(and optional adaptive estimates eta_hat0 (N, m)) to t_final, on
``predef_env.vector.QuantizedElectromechVectorEnv`` or, with ``vector="serial"`` (or when
that module is missing), on :class:`SerialVectorEnv` over N single environments. It
returns a :class:`BatchResult`: per run the settling time (s), max |e| after T_j (rad),
IAE (rad s), peak |u| (rad/s^3), control energy ((rad/s^3)^2 s), quantizer switches and
the divergence flag, plus the error trace e (N, n_steps) (rad).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from agents.experiments.evaluate import episode_seeds
from agents.experiments.metrics import settling_time_batch
from agents.policy import load_policy
from agents.run_config import RunConfig, env_settings, make_env
from predef_env.config import ConfigError

__all__ = ["BatchResult", "run_batch", "SerialVectorEnv", "make_vector_env"]


class SerialVectorEnv:
    """Fallback with the vector env's API (``reset(seed=[..], options={"x0": (N, m)})``,
    ``step(actions (N, 1))`` -> infos dict of arrays) over N single environments.

    Used only when :mod:`predef_env.vector` is not importable, and as its cross-check in the
    tests; a row that has ended is not stepped again (its outputs repeat).
    """

    def __init__(self, num_envs: int, **env_kwargs: Any):
        from predef_env import QuantizedElectromechEnv

        self.num_envs = num_envs
        self.envs = [QuantizedElectromechEnv(**env_kwargs) for _ in range(num_envs)]
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: Sequence[int] | None = None, options: Mapping[str, Any] | None = None):
        x0 = None if options is None else options.get("x0")
        out = [env.reset(seed=None if seed is None else int(seed[i]),
                         options=None if x0 is None else {"x0": np.asarray(x0)[i]})
               for i, env in enumerate(self.envs)]
        self._done[:] = False
        self._last = [(o, 0.0, False, False, info) for o, info in out]
        return np.stack([o for o, _ in out]), self._stack([info for _, info in out])

    def step(self, actions: np.ndarray):
        actions = np.asarray(actions).reshape(self.num_envs, -1)
        for i, env in enumerate(self.envs):
            if not self._done[i]:
                res = env.step(actions[i])
                self._last[i] = res
                self._done[i] = res[2] or res[3]
        obs, rew, term, trunc, infos = zip(*self._last)
        return (np.stack(obs), np.array(rew), np.array(term), np.array(trunc), self._stack(infos))

    @staticmethod
    def _stack(infos: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
        return {k: np.array([info[k] for info in infos]) for k in infos[0]}

    def close(self) -> None:
        pass


def make_vector_env(run_cfg: RunConfig, n: int, vector: str = "auto"):
    """The batched environment: ``QuantizedElectromechVectorEnv`` or the serial fallback."""
    if vector not in ("auto", "vector", "serial"):
        raise ConfigError(f"vector must be 'auto', 'vector' or 'serial', got {vector!r}")
    if vector != "serial":
        try:
            from predef_env.vector import QuantizedElectromechVectorEnv  # noqa: PLC0415
        except ImportError:
            if vector == "vector":
                raise
            warnings.warn("predef_env.vector is not available: stepping the batch serially "
                          "(slow)", RuntimeWarning, stacklevel=3)
        else:
            return QuantizedElectromechVectorEnv(n, **env_settings(run_cfg)), "vector"
    return SerialVectorEnv(n, **env_settings(run_cfg)), "serial"


@dataclasses.dataclass
class BatchResult:
    """Per-run results of a batched closed loop (row i = start state i).

    ``settling_time`` (n,) s (inf: never settles in the band), ``max_abs_error_after_T`` (n,)
    rad, ``iae`` (n,) rad s, ``peak_abs_u`` (n,) rad/s^3, ``control_energy`` (n,)
    (rad/s^3)^2 s, ``quantizer_switches`` (n,), ``diverged`` (n,) bool, ``t`` (n_steps,) s,
    ``e`` (n, n_steps) rad (the error after each step; inf after a run diverged), plus the
    backend used (``vector`` or ``serial``) and the wall time of the loop (s).
    """

    settling_time: np.ndarray
    max_abs_error_after_T: np.ndarray
    iae: np.ndarray
    peak_abs_u: np.ndarray
    control_energy: np.ndarray
    quantizer_switches: np.ndarray
    diverged: np.ndarray
    t: np.ndarray
    e: np.ndarray
    backend: str
    wall_s: float


def run_batch(run_cfg: RunConfig, x0: np.ndarray, eta_hat0: np.ndarray | None = None,
              seeds: Sequence[int] | None = None, policy_spec: str | Any = "analytic",
              band: float | None = None, vector: str = "auto") -> BatchResult:
    """Step N closed loops together from start states ``x0`` (N, m) until t_final.

    The policy's ``predict`` gets the (N, obs_dim) observation; a policy with an ``eta_hat``
    attribute (the adaptive controllers) starts from ``eta_hat0`` (N, m) when given, else
    from its configured value. ``seeds`` seed each environment's reset (random references,
    parameter draws, noise). A run that ends early (diverged) has e = inf from then on.
    ``policy_spec`` is a spec for :func:`agents.policy.load_policy`, or a policy object with a
    batched ``predict`` (used as is, e.g. an ablated controller; it is reset first).
    """
    x0 = np.asarray(x0, dtype=float)
    n = x0.shape[0]
    env1 = make_env(run_cfg)  # metadata (dt, horizon, T_j) and the policy's environment
    policy = (load_policy(policy_spec, run_cfg, env1) if isinstance(policy_spec, str)
              else policy_spec)
    band = run_cfg.band if band is None else float(band)
    n_steps, dt, T = env1.n_steps, env1.dt, env1.T
    venv, backend = make_vector_env(run_cfg, n, vector)
    seeds = list(episode_seeds(0, n) if seeds is None else seeds)
    t0 = time.perf_counter()
    obs, _ = venv.reset(seed=seeds, options={"x0": x0})
    if hasattr(policy, "reset"):
        policy.reset()
    if eta_hat0 is not None and hasattr(policy, "eta_hat"):
        policy.eta_hat = np.array(eta_hat0, dtype=float).reshape(n, -1)
    E = np.full((n, n_steps), np.inf)
    peak = np.zeros(n)
    energy = np.zeros(n)
    switches = np.zeros(n, dtype=int)
    q_prev = None
    alive = np.ones(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    state = None
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            action, state = policy.predict(obs, state=state, episode_start=None, deterministic=True)
            action = np.asarray(action, dtype=np.float32).reshape(n, 1)
            obs, _, term, trunc, infos = venv.step(action)
            e = np.asarray(infos["e"], dtype=float)
            u = np.abs(np.asarray(infos["u"], dtype=float))
            q = np.asarray(infos["q"], dtype=float)
            E[alive, k] = e[alive]
            peak = np.where(alive, np.maximum(peak, np.where(np.isnan(u), np.inf, u)), peak)
            energy += np.where(alive, u * u * dt, 0.0)
            if q_prev is not None:
                switches += alive & (q != q_prev)
            q_prev = q
            diverged |= alive & np.asarray(infos["diverged"], dtype=bool)
            alive &= ~(np.asarray(term, dtype=bool) | np.asarray(trunc, dtype=bool))
            if not alive.any():
                break
    wall = time.perf_counter() - t0
    venv.close()
    t = (np.arange(n_steps) + 1) * dt
    after = t >= T
    absE = np.abs(E)
    absE[np.isnan(absE)] = np.inf
    return BatchResult(
        settling_time=settling_time_batch(t, E, band),
        max_abs_error_after_T=absE[:, after].max(axis=1) if after.any() else np.full(n, np.nan),
        iae=np.where(diverged, np.inf, np.sum(np.where(np.isfinite(absE), absE, 0.0), axis=1) * dt),
        peak_abs_u=peak, control_energy=energy, quantizer_switches=switches, diverged=diverged,
        t=t, e=E, backend=backend, wall_s=wall)
