"""N closed loops stepped as one batch: the vector environment and a batched ``predict``.

:func:`run_batch` steps N copies of a run config's closed loop from start states x0 (N, m)
(and optional adaptive estimates eta_hat0 (N, m)) to t_final, on
``predef_env.vector.QuantizedElectromechVectorEnv`` or, with ``vector="serial"`` (or when
that module is missing), on :class:`SerialVectorEnv` over N single environments. It
returns a :class:`BatchResult`: per run the settling time (s), max |e| after T_j (rad),
IAE (rad s), peak |u| (rad/s^3), control energy ((rad/s^3)^2 s), quantizer switches and
the divergence and ended-early flags, plus the error trace e (N, n_steps) (rad), and an
optimising policy's ``solver_stats`` (:func:`solver_stats`: the MPC's counts).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from agents.experiments.metrics import settling_time_batch
from agents.experiments.rollout import Trajectory
from agents.experiments.seeding import episode_seeds
from agents.policy import load_policy
from agents.run_config import RunConfig, env_settings, make_env
from predef_env.config import ConfigError

__all__ = ["BatchResult", "run_batch", "solver_stats", "run_episodes_batched", "SerialVectorEnv",
           "make_vector_env"]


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
    (rad/s^3)^2 s, ``quantizer_switches`` (n,), ``diverged`` (n,) bool, ``ended_early`` (n,)
    bool (the episode ended before t_final: at a physical limit of an RL id or by
    divergence; its e is inf from then on, so it does not settle), ``t`` (n_steps,) s,
    ``e`` (n, n_steps) rad (the error after each step; inf after a run diverged), plus the
    backend used (``vector`` or ``serial``), the wall time of the loop (s) and the policy's
    ``solver_stats`` (:func:`solver_stats`; None for most).
    """

    settling_time: np.ndarray
    max_abs_error_after_T: np.ndarray
    iae: np.ndarray
    peak_abs_u: np.ndarray
    control_energy: np.ndarray
    quantizer_switches: np.ndarray
    diverged: np.ndarray
    ended_early: np.ndarray
    t: np.ndarray
    e: np.ndarray
    backend: str
    wall_s: float
    solver_stats: dict[str, Any] | None = None


def solver_stats(policy: Any) -> dict[str, Any] | None:
    """A copy of ``policy.solver_stats`` (through an adapter too: the MPC's counts of control
    steps, QP solves, failures and safe-input steps), or None for a policy without one."""
    stats = getattr(policy, "solver_stats", None)
    return dict(stats) if isinstance(stats, dict) else None


def run_batch(run_cfg: RunConfig, x0: np.ndarray, eta_hat0: np.ndarray | None = None,
              seeds: Sequence[int] | None = None, policy_spec: str | Any = "analytic",
              band: float | None = None, vector: str = "auto",
              progress: bool = False) -> BatchResult:
    """Step N closed loops together from start states ``x0`` (N, m) until t_final.

    ``progress``: a bar over the control steps (on a terminal only, :mod:`agents.progress`).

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
    ended_early = np.zeros(n, dtype=bool)
    state = None
    levels = getattr(env1.quantizer, "has_levels", True)  # no quantizer: no switches
    from agents.progress import progress_bar  # noqa: PLC0415

    bar = progress_bar(total=n_steps, desc=f"{n} runs", unit="step", enabled=progress)
    with np.errstate(over="ignore", invalid="ignore"), bar:
        for k in range(n_steps):
            if k % 100 == 0:
                bar.update(min(100, n_steps - k))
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
                switches += alive & (q != q_prev) & levels
            q_prev = q
            diverged |= alive & np.asarray(infos["diverged"], dtype=bool)
            done = np.asarray(term, dtype=bool) | np.asarray(trunc, dtype=bool)
            ended_early |= alive & done & (k < n_steps - 1)
            alive &= ~done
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
        ended_early=ended_early, t=t, e=E, backend=backend, wall_s=wall,
        solver_stats=solver_stats(policy))


def run_episodes_batched(run_cfg: RunConfig, policy: Any, seeds: Sequence[int],
                         x0: Sequence[float] | None = None) -> list[Trajectory]:
    """Episodes of ``policy``, one per seed, stepped together in one vector env.

    The batched counterpart of calling :func:`agents.experiments.rollout.run_episode` once per
    seed on ``make_env(run_cfg)``: row i is reset with ``seeds[i]`` (and ``x0``), the policy
    is reset once and then gets one batched ``predict`` on the (N, obs_dim) observation per
    step, and each row is recorded until its episode ends. Returns the N trajectories, equal
    to the per-episode ones to rounding (the vector env's and the policy's batched
    arithmetic; tested to 1e-9).
    """
    n = len(seeds)
    venv, _ = make_vector_env(run_cfg, n, "vector")
    options = None if x0 is None else {"x0": np.asarray(x0, dtype=float)}
    obs, info = venv.reset(seed=[int(s) for s in seeds], options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    n_max, m = venv.n_steps, venv.order
    t = np.zeros((n, n_max + 1))
    x = np.zeros((n, n_max + 1, m))
    yr = np.zeros((n, n_max + 1))
    u, q, rew = (np.zeros((n, n_max)) for _ in range(3))
    has_eta = hasattr(policy, "eta_hat")
    eta = np.zeros((n, n_max + 1, m)) if has_eta else None
    x[:, 0], yr[:, 0] = venv.state, info["yr"]
    if has_eta:
        eta[:, 0] = policy.eta_hat
    length = np.full(n, n_max)  # steps made by each row
    diverged = np.zeros(n, dtype=bool)
    switches = np.zeros(n, dtype=np.int64)
    clipped = np.zeros(n, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    state = None
    for k in range(n_max):
        action, state = policy.predict(obs, state=state, episode_start=None, deterministic=True)
        obs, r, term, trunc, info = venv.step(np.asarray(action, dtype=np.float32).reshape(n, 1))
        rows = np.flatnonzero(alive)
        t[rows, k + 1], x[rows, k + 1], yr[rows, k + 1] = info["t"][rows], venv.state[rows], info["yr"][rows]
        u[rows, k], q[rows, k], rew[rows, k] = info["u"][rows], info["q"][rows], r[rows]
        clipped[rows] += info["action_clipped"][rows]
        if has_eta:
            eta[rows, k + 1] = np.broadcast_to(policy.eta_hat, (n, m))[rows]
        ended = alive & (term | trunc)
        if ended.any():
            idx = np.flatnonzero(ended)
            length[idx] = k + 1
            diverged[idx] = info["diverged"][idx]
            switches[idx] = info["quantizer_switches"][idx]
            alive &= ~ended
            if not alive.any():
                break
    venv.close()
    out = []
    for i in range(n):
        L = int(length[i])
        out.append(Trajectory(t=t[i, :L + 1], x=x[i, :L + 1], yr=yr[i, :L + 1],
                              e=x[i, :L + 1, 0] - yr[i, :L + 1], u=u[i, :L], q=q[i, :L],
                              reward=rew[i, :L], eta_hat=None if eta is None else eta[i, :L + 1],
                              diverged=bool(diverged[i]), quantizer_switches=int(switches[i]),
                              dt=venv.dt, predefined_time=venv.T, clipped_steps=int(clipped[i])))
    return out
