"""One episode of any policy through the environment -> a :class:`Trajectory`.

:func:`run_episode` drives any object
with the SB3 ``predict`` signature (:class:`agents.policy.Policy`) through the environment
and records everything the metrics, plots and tables need.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from predef_env import QuantizedElectromechEnv

__all__ = ["Trajectory", "run_episode"]


@dataclasses.dataclass
class Trajectory:
    """Samples of one episode at the control period. Row k is the state at t[k].

    t (n+1,) s; x (n+1, m); yr (n+1,) rad; e (n+1,) rad; u, q (n,) the action applied on
    [t_k, t_k+1) and its quantized value; reward (n,); eta_hat (n+1, m) if the policy has
    adaptive estimates, else None.
    """

    t: np.ndarray
    x: np.ndarray
    yr: np.ndarray
    e: np.ndarray
    u: np.ndarray
    q: np.ndarray
    reward: np.ndarray
    eta_hat: np.ndarray | None
    diverged: bool
    quantizer_switches: int
    dt: float
    predefined_time: float
    clipped_steps: int = 0

    def metrics(self, band: float = 0.05) -> dict[str, Any]:
        """The harness metrics (:func:`agents.experiments.metrics.compute_metrics`) of this episode."""
        from agents.experiments.metrics import compute_metrics

        n = len(self.u)
        out = compute_metrics(self.t[1:n + 1], self.e[1:n + 1], self.u, self.q, self.dt,
                              self.predefined_time, band=band, diverged=self.diverged)
        out["quantizer_switches"] = int(self.quantizer_switches)
        out["clipped_steps"] = int(self.clipped_steps)
        out["return"] = float(np.sum(self.reward))
        return out

    def save(self, path: str | Path) -> None:
        """Write an NPZ with every array and the scalars."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in dataclasses.asdict(self).items() if v is not None}
        np.savez_compressed(path, **arrays)

    def save_csv(self, path: str | Path) -> None:
        """One row per sample: t, x1..xm, yr, e, u, q (u, q of the step starting at t)."""
        m = self.x.shape[1]
        cols = [self.t, *self.x.T, self.yr, self.e,
                np.append(self.u, np.nan), np.append(self.q, np.nan)]
        header = ["t", *[f"x{i + 1}" for i in range(m)], "yr", "e", "u", "q"]
        if self.eta_hat is not None:
            cols += list(self.eta_hat.T)
            header += [f"eta_hat{i + 1}" for i in range(self.eta_hat.shape[1])]
        np.savetxt(path, np.column_stack(cols), delimiter=",", header=",".join(header),
                   comments="", fmt="%.10g")


def run_episode(env: QuantizedElectromechEnv, policy: Any, seed: int | None = None,
                x0: Sequence[float] | None = None, progress: bool = False,
                deterministic: bool = True) -> Trajectory:
    """Run ``policy`` for one episode of ``env`` (until terminated or truncated).

    The policy is reset first (``policy.reset(seed)`` if it has one); its ``predict`` gets the
    raw observation and is called once per control step.

    Args:
        env: the (unwrapped) environment.
        policy: anything with the :class:`~agents.policy.Policy` ``predict``.
        seed: the episode's seed (``env.reset(seed=...)`` and ``policy.reset``).
        x0: a fixed start state (rad, rad/s, rad/s^2); None draws one.
        progress: a progress bar over the steps (on a terminal only).
        deterministic: passed to ``predict``.

    Returns:
        The trajectory (times, states, reference, u, Q(u), rewards, info flags) with its
        :meth:`Trajectory.metrics`.
    """
    base = env.unwrapped if hasattr(env, "unwrapped") else env
    options = None if x0 is None else {"x0": list(x0)}
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset(seed)
    n_max = base.n_steps
    m = base.order
    t = np.zeros(n_max + 1)
    x = np.zeros((n_max + 1, m))
    yr = np.zeros(n_max + 1)
    u = np.zeros(n_max)
    q = np.zeros(n_max)
    rew = np.zeros(n_max)
    has_eta = hasattr(policy, "eta_hat")
    eta = np.zeros((n_max + 1, m)) if has_eta else None
    x[0], yr[0] = base.state, info["yr"]
    if has_eta:
        eta[0] = policy.eta_hat
    diverged, clipped, k = False, 0, 0
    bar = _progress(n_max, progress)
    state = None
    for k in range(n_max):
        action, state = policy.predict(obs, state=state, episode_start=None,
                                       deterministic=deterministic)
        obs, r, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32)
                                                       .reshape(1))
        t[k + 1], x[k + 1], yr[k + 1] = info["t"], base.state, info["yr"]
        u[k], q[k], rew[k] = info["u"], info["q"], r
        clipped += bool(info.get("action_clipped", False))
        if has_eta:
            eta[k + 1] = policy.eta_hat
        if bar is not None and k % 100 == 0:
            bar.update(min(100, n_max - k))
        if terminated or truncated:
            diverged = bool(info.get("diverged", False))
            break
    if bar is not None:
        bar.close()
    n = k + 1
    return Trajectory(t=t[:n + 1], x=x[:n + 1], yr=yr[:n + 1], e=x[:n + 1, 0] - yr[:n + 1],
                      u=u[:n], q=q[:n], reward=rew[:n],
                      eta_hat=None if eta is None else eta[:n + 1], diverged=diverged,
                      quantizer_switches=int(info["quantizer_switches"]), dt=base.dt,
                      predefined_time=base.T, clipped_steps=clipped)


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from agents.progress import progress_bar

    return progress_bar(total=total, unit="step", desc="simulate", enabled=enabled)
