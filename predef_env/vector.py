"""QuantizedElectromechVectorEnv: N environments stepped as numpy arrays.

A :class:`gymnasium.vector.VectorEnv` whose sub-environments are rows of arrays, running the
single env's code (:class:`predef_env.env.QuantizedElectromechEnv`): the batched kernels
(:mod:`predef_env.dynamics`, ``Quantizer.batch``) and, from :mod:`predef_env.step_terms`,
:func:`task_reward`, :func:`observation_entries` and :func:`step_info`; a template single env
built from the same config supplies the spaces, scales and bounds. That is the ``"arrays"``
backend; for a few environments (N <= ``LOOP_MAX_ENVS``) the ``"loop"`` backend steps N
single envs in turn, as there the fixed cost of the array operations (hundreds of us per
step) exceeds N single steps (tens of us each).

Equivalence: each sub-environment has its own generator (``np_random`` of a single env) and
consumes it in the single env's order (:mod:`predef_env.randomization`), so
``reset(seed=[s_0, .., s_{N-1}])`` and the same actions reproduce N single envs reset with
those seeds: states, obs, rewards, flags and infos agree to rounding (1e-9; the batched
kernels differ from the scalar paths by a few ulp). Randomised tasks stay array code
(:mod:`predef_env.vector_rows`: a plant per row, per-row references and phases, noise
served from blocks).

Autoreset (``metadata["autoreset_mode"]``, Gymnasium 1.x): ``NEXT_STEP`` (default, as
Gymnasium's own vector envs): the step after an episode ends resets that sub-environment,
ignores its action and returns its reset observation and info with reward 0 and both flags
False. ``SAME_STEP``: the sub-environment is reset in the step it ends; the returned obs and
info are the reset ones, ``info["final_obs"]`` / ``info["final_info"]`` hold the last ones.
``DISABLED``: reset it yourself with ``reset(options={"reset_mask": mask})``.

``info``: (N,) arrays of the single env's keys with ``_key`` masks
(:mod:`predef_env.vector_info`). :class:`predef_env.sb3.SB3VecEnvAdapter` presents the env
as a Stable-Baselines3 ``VecEnv``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from operator import itemgetter
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from predef_env.config import ConfigError, check_choice, from_dict
from predef_env.constraints import INFO_DTYPES as _CONSTRAINT_DTYPES
from predef_env.constraints import constrained_reward, monitor
from predef_env.env import QuantizedElectromechEnv
from predef_env.env_config import RENDER_MODES, EnvConfig
from predef_env.step_terms import end_penalty, observation_entries, step_info, task_reward
from predef_env.vector_info import INFO_DTYPES as _INFO_DTYPES
from predef_env.vector_info import (
    as_autoreset_mode,
    final_entries,
    reset_arguments,
    scatter_rows,
    stack_infos,
    stack_values,
    step_actions,
    with_masks,
    x0_rows_of,
)
from predef_env.vector_render import VectorFrames
from predef_env.vector_rows import EpisodeRows

__all__ = ["QuantizedElectromechVectorEnv"]

LOOP_MAX_ENVS = 8  # backend="auto": the loop backend up to this N (measured crossover ~16)

class QuantizedElectromechVectorEnv(gym.vector.VectorEnv):
    """N sub-environments of :class:`QuantizedElectromechEnv` stepped as arrays.

    Args:
        num_envs: N >= 1.
        config: an :class:`EnvConfig` or mapping; keyword arguments are its fields, as for
            the single env (all sub-environments share the config).
        autoreset_mode: :class:`gymnasium.vector.AutoresetMode`, its value ("NextStep") or
            name ("next_step").
        max_episode_steps: optional step limit, as the ``TimeLimit`` wrapper of
            ``gymnasium.make`` (``make_vec`` passes the registered 4000): truncated when a
            sub-environment has made this many steps since its reset, even if it terminates.
        backend: ``"arrays"`` (the batched kernels), ``"loop"`` (N single envs in turn; the
            fixed cost of the array operations dominates for a few envs) or ``"auto"``
            (``"loop"`` for N <= ``LOOP_MAX_ENVS`` = 8). Both give the same results.
        render_envs: with a ``render_mode`` (a config field, as for the single env), the
            sub-environments 0..render_envs-1 are drawn: :meth:`render` returns their frames
            (``"rgb_array"``; SB3's ``VecEnv.render`` tiles them) or shows them in a grid
            (``"human"``). Default 1: sub-environment 0.

    Attribute ``step_infos`` (default True): False skips the step infos (``step``'s info is
    ``{}``; SAME_STEP's holds ``final_obs`` and an empty ``final_info``) for callers that read
    none; :class:`~predef_env.sb3.SB3VecEnvAdapter` with ``info_keys=()`` sets it. Rendering
    keeps them.

    Observations (N, 2m+4) float32, rewards (N,) float64, actions (N, 1) (u in rad/s^3).
    """

    def __init__(self, num_envs: int, config: EnvConfig | Mapping[str, Any] | None = None, *,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 max_episode_steps: int | None = None, backend: str = "auto", render_envs: int = 1,
                 **kwargs: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ConfigError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.num_envs = n = int(num_envs)
        if isinstance(config, EnvConfig):
            if kwargs:
                config = dataclasses.replace(config, **kwargs)
        else:
            config = from_dict(EnvConfig, {**dict(config or {}), **kwargs},
                               "QuantizedElectromechVectorEnv")
        # The template single env owns spaces, scales, bounds and the episode draws; the
        # vector env draws the frames itself (sub-envs get no render mode).
        sub_config = dataclasses.replace(config, render_mode=None)
        self._env = env = QuantizedElectromechEnv(sub_config)
        self.config = config
        self.render_mode = config.render_mode
        self.metadata = {"render_modes": list(RENDER_MODES), "render_fps": env.metadata["render_fps"]}
        if int(render_envs) != render_envs or not 1 <= render_envs <= n:
            raise ConfigError(f"render_envs must be an integer in [1, num_envs={n}], "
                              f"got {render_envs!r}")
        self._frames = None  # rendering only: never read by the dynamics
        if self.render_mode is not None:
            self._frames = VectorFrames(self.render_mode, int(render_envs), env.dt, env.T,
                                        config.reward.band, env.quantizer,
                                        self.metadata["render_fps"])
        self.autoreset_mode = autoreset_mode
        if max_episode_steps is not None and (int(max_episode_steps) != max_episode_steps
                                              or max_episode_steps < 1):
            raise ConfigError(f"max_episode_steps must be None or an integer >= 1, "
                              f"got {max_episode_steps!r}")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)

        self.single_observation_space = env.observation_space
        self.single_action_space = env.action_space
        self.observation_space = batch_space(env.observation_space, n)
        self.action_space = batch_space(env.action_space, n)
        self.order = m = env.order
        self.dt, self.T, self.n_steps, self.u_max = env.dt, env.T, env.n_steps, env.u_max
        self.obs_index = env.obs_index
        self.quantizer = env.quantizer
        self.reference = env.reference
        self._bound = np.array(env.divergence_bound)
        self._noisy = bool(np.any(env.noise_std))
        self._inv_scale = 1.0 / env.obs_scale if config.normalize_obs else None
        self._obs_high = env.observation_space.high
        self._obs_high_rows = np.tile(self._obs_high, (n, 1))
        self._obs_low_rows = -self._obs_high_rows
        # What each row draws at reset and reads in step (plant, reference, phase, noise).
        self._rows = rows = EpisodeRows(n, env)

        self._x = np.zeros((n, m))
        self._k = np.zeros(n, dtype=np.int64)  # steps since reset (the loop backend counts too)
        self._q = np.zeros(n)
        self._qstate = self.quantizer.init_batch(n)
        self._switches = np.zeros(n, dtype=np.int64)
        # Per-row constants of the true plant (episode_constants), updated in place by
        # rows.start: M, L for the constraint monitor, u per unit action, the q factor.
        self._row_M, self._row_L = rows.M, rows.L
        self._row_upa, self._row_qf = rows.u_per_action, rows.q_factor
        self._a_max = env.action_bound
        self._constraint_mode = env.constraint_mode
        self._info_dtypes = dict(_INFO_DTYPES)
        if env.constraint_mode != "off":
            self._info_dtypes.update(_CONSTRAINT_DTYPES)
        self._info_values = itemgetter(*self._info_dtypes)  # a single env's info, in key order
        self._queue = np.zeros((n, env.dead_time_steps)) if env.dead_time_steps else None
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._obs = np.zeros((n, len(self.obs_index)), dtype=np.float32)
        self._needs_reset = True
        self.step_infos = True
        check_choice("backend", backend, ("auto", "arrays", "loop"))
        if backend == "auto":
            backend = "loop" if n <= LOOP_MAX_ENVS else "arrays"
        self.backend = backend
        # "loop": N single envs stepped in turn (their own code: faster for a few envs).
        # Deep copies: a config may hold stateful quantizer or reference instances.
        self._envs = ([QuantizedElectromechEnv(copy.deepcopy(sub_config)) for _ in range(n)]
                      if backend == "loop" else None)

    # --- properties ----------------------------------------------------------------------
    @property
    def autoreset_mode(self) -> AutoresetMode:
        return self._autoreset_mode

    @autoreset_mode.setter
    def autoreset_mode(self, mode: AutoresetMode | str) -> None:
        self._autoreset_mode = as_autoreset_mode(mode)
        self.metadata["autoreset_mode"] = self._autoreset_mode

    @property
    def state(self) -> np.ndarray:
        """Plant states x (N, m) (read-only view)."""
        v = self._x.view() if self._envs is None else np.array([e.state for e in self._envs])
        v.flags.writeable = False
        return v

    @property
    def t(self) -> np.ndarray:
        """Time of each sub-environment's state (N,), s."""
        return self._k * self.dt

    @property
    def sub_np_random(self) -> list[np.random.Generator | None]:
        """The sub-environments' generators (the single envs' ``np_random``).

        With measurement noise (arrays backend) a generator may be ahead of the single env's
        by noise drawn in advance (:mod:`predef_env.randomization`).
        """
        if self._envs is not None:
            return [e.np_random for e in self._envs]
        return list(self._rows.random.generators)

    # --- reset ---------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all sub-environments (or those in ``options["reset_mask"]``).

        Args:
            seed: None (keep each generator; fresh ones from entropy), an int s (seeds s+i, as
                :class:`~gymnasium.vector.SyncVectorEnv`) or a list of N ints/None.
            options: ``x0`` ((m,) or (N, m), rad, rad/s, rad/s^2) and ``reset_mask`` ((N,) bool).

        Returns:
            ``(observations, infos)``: an (N, 2m+4) array and the batched info dict.

        Raises:
            ConfigError: an unknown option, or an ``x0`` of the wrong shape or out of bounds.
        """
        n = self.num_envs
        seeds, idx, options = reset_arguments(seed, options, n, ("x0",))
        x0_rows = (x0_rows_of(options["x0"], idx, (n, self.order), self._env.check_x0)
                   if "x0" in options else None)
        obs, info = self._reset_rows(idx, seeds, x0_rows)
        if self._frames is not None:
            self._record(info, idx, reset=True)
        self._obs[idx] = obs
        self._autoreset[idx] = False
        self._needs_reset = False
        if len(idx) == n:
            return self._obs.copy(), with_masks(info, np.ones(n, dtype=np.bool_))
        mask = np.zeros(n, dtype=np.bool_)
        mask[idx] = True
        return self._obs.copy(), with_masks(scatter_rows(info, idx, n), mask)

    def _reset_rows(self, idx: np.ndarray, seeds: Sequence[int | None] | None,
                    x0_rows: list[Any] | None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Reset sub-environments idx (draws per generator, as the single env's reset)."""
        if self._envs is not None:
            out = [self._envs[i].reset(seed=None if seeds is None else seeds[i],
                                       options=None if x0_rows is None else {"x0": x0_rows[j]})
                   for j, i in enumerate(idx.tolist())]
            self._k[idx] = 0
            return (np.stack([o for o, _ in out]),
                    stack_infos([inf for _, inf in out], self._info_dtypes))
        limit = self.n_steps if self.max_episode_steps is None else min(self.n_steps,
                                                                        self.max_episode_steps)
        x0 = self._rows.start(idx, seeds, x0_rows, 1 + limit)
        self._x[idx] = x0
        self._k[idx] = 0
        self._q[idx] = 0.0
        self._switches[idx] = 0
        if self._queue is not None:
            self._queue[idx] = 0.0
        fresh = self.quantizer.init_batch(len(idx))
        for key, value in fresh.items():
            self._qstate[key][idx] = value
        k = np.zeros(len(idx), dtype=np.int64)
        yr = self._rows.yr(k, idx)
        zeros = np.zeros(len(idx))
        obs = self._observation(x0, yr, zeros, zeros, idx, None)
        false = np.zeros(len(idx), dtype=np.bool_)
        info = step_info(zeros.copy(), zeros.copy(), zeros.copy(), x0[:, 0] - yr[0], yr[0].copy(),
                         np.zeros(len(idx), dtype=np.int64), false, false.copy())
        if self._constraint_mode != "off":
            info.update(monitor(x0[:, 1], x0[:, 2], zeros, self._row_M[idx], self._row_L[idx],
                                self.config.constraints))
        return obs, info

    # --- step ----------------------------------------------------------------------------
    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Advance every sub-environment one control period dt with its action.

        Args:
            actions: (N,) or (N, 1) array of u (rad/s^3, or supply fractions on the RL ids).

        Returns:
            ``(observations, rewards, terminations, truncations, infos)``, each batched over
            the N rows; ended rows are reset by the autoreset mode.

        Raises:
            gymnasium.error.ResetNeeded: :meth:`reset` was not called first.
        """
        if self._needs_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        n, mode = self.num_envs, self._autoreset_mode
        pending = self._autoreset
        u, any_pending = step_actions(actions, n, pending, mode)
        infos = self.step_infos or self._frames is not None
        step_rows = self._step_arrays if self._envs is None else self._step_loop
        obs, reward, terminated, truncated, info = step_rows(u, pending, any_pending, infos)
        if self.max_episode_steps is not None:
            truncated |= self._k >= self.max_episode_steps

        if any_pending:  # NEXT_STEP
            idx = np.flatnonzero(pending)
            obs[idx], rinfo = self._reset_rows(idx, None, None)
            for key in (rinfo if infos else ()):
                info[key][idx] = rinfo[key]
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
        done = terminated | truncated
        self._autoreset = done
        if mode is AutoresetMode.SAME_STEP and done.any():
            idx = np.flatnonzero(done)
            finals = final_entries(obs, info, done, self._info_dtypes if infos else ())
            obs[idx], rinfo = self._reset_rows(idx, None, None)
            for key in (rinfo if infos else ()):
                info[key][idx] = rinfo[key]
            info.update(finals)
            self._autoreset = np.zeros(n, dtype=np.bool_)
        self._obs = obs
        if self._frames is not None:
            self._record(info, np.arange(len(self._frames.traces)))
        return obs.copy(), reward, terminated, truncated, info

    def _step_arrays(self, u: np.ndarray, pending: np.ndarray, any_pending: bool,
                     infos: bool) -> tuple:
        """Step all rows with the batched kernels (rows in ``pending`` give placeholders);
        the info comes with its masks (``infos`` False: none)."""
        with np.errstate(all="ignore"):  # ended (possibly non-finite) rows being replaced
            a_max = self._a_max
            clipped = np.abs(u) > a_max
            u = np.maximum(u, -a_max)  # np.clip, without its overhead
            np.minimum(u, a_max, out=u)
            if self._row_qf is not None:  # action_units "supply_fraction": a -> u (rad/s^3)
                u = u * self._row_upa
            q = self.quantizer.batch(u, self._qstate)
            levels = self.quantizer.has_levels  # no quantizer: no levels, no switches
            if self._queue is None:
                self._switches += (q != self._q) & levels
            else:  # dead time: the plant gets the oldest queued Q(u)
                queue = self._queue
                self._switches += (q != queue[:, -1]) & levels
                applied = queue[:, 0].copy()
                queue[:, :-1] = queue[:, 1:]
                queue[:, -1] = q
                q = applied
            x_in = np.where(pending[:, None], 0.0, self._x) if any_pending else self._x
            x = self._rows.advance(x_in, q, self._k)
            self._k += 1
            k = self._k
            ax = np.abs(x)
            ok = ax[:, 0] <= self._bound[0]  # per column: np.all(axis=1) is slow on (N, 3)
            for j in range(1, self.order):
                ok &= ax[:, j] <= self._bound[j]
            diverged = ~ok
            self._x, self._q = x, q
            yr = self._rows.yr(k)
            x0 = x[:, 0]
            e_info = x0 - yr[0]
            e = np.where(np.isfinite(x0), e_info, np.inf)
            t = k * self.dt
            steps_left, worst = self.n_steps - k, self._env.worst_step_cost
            reward = task_reward(e, u, t, diverged, self.config.reward, self.T,
                                 end_penalty(self.config.reward.divergence_penalty, steps_left,
                                             worst))
            terminated = diverged.copy()
            if self._constraint_mode != "off":
                cc = self.config.constraints
                degrees = monitor(x[:, 1], x[:, 2], u, self._row_M, self._row_L, cc)
                reward, terminated = constrained_reward(
                    reward, terminated, degrees, self._constraint_mode, cc,
                    end_penalty(cc.termination_penalty, steps_left, worst))
            truncated = (k >= self.n_steps) & ~terminated
            skip = pending if any_pending else None
            qo = q if self._row_qf is None else q * self._row_qf
            obs = self._observation(x, yr, t, qo, None, terminated, skip)
        if not infos:
            return obs, reward, terminated, truncated, {}
        # Fresh arrays: later resets write into the env's own q, x and switch counts in place.
        info = step_info(t, u, q.copy(), e_info, yr[0].copy(), self._switches.copy(), diverged,
                         clipped)
        if self._constraint_mode != "off":
            info.update(degrees)
        return obs, reward, terminated, truncated, with_masks(info, np.ones(len(u), np.bool_))

    def _step_loop(self, u: np.ndarray, pending: np.ndarray, any_pending: bool,
                   infos: bool) -> tuple:
        """Step each single env in turn (rows in ``pending`` give placeholders); the info
        comes with its masks (``infos`` False: none)."""
        n = self.num_envs
        obs = np.zeros((n, len(self.obs_index)), dtype=np.float32)
        reward = np.zeros(n)
        terminated, truncated = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
        values: list[tuple | None] = []  # each row's info values, in the info keys' order
        for i, (env, ui, skip) in enumerate(zip(self._envs, u.reshape(-1, 1), pending.tolist())):
            if skip:
                values.append(None)
                continue
            obs[i], reward[i], terminated[i], truncated[i], info = env.step(ui)
            if infos:
                values.append(self._info_values(info))
        self._k += 1  # pending rows are reset (k = 0) after this step
        return (obs, reward, terminated, truncated,
                stack_values(values, self._info_dtypes) if infos else {})

    def _observation(self, x: np.ndarray, yr: np.ndarray, t: np.ndarray, q: np.ndarray,
                     idx: np.ndarray | None, diverged: np.ndarray | None,
                     skip: np.ndarray | None = None) -> np.ndarray:
        """Observations (len, 2m+4) float32 as the single env's, for sub-environments idx.

        Measurement noise (x + std z on the noisy states) is drawn from each sub-environment's
        generator (rows in ``skip``, about to be reset, draw nothing).
        """
        cols = list(x.T)
        if self._noisy:
            noise = self._rows.random.noise_columns(idx, skip)
            for j, c in enumerate(self._rows.random.noise_cols.tolist()):
                cols[c] = cols[c] + noise[j]
        entries = observation_entries(cols, yr, t / self.T, q)
        out = np.empty((x.shape[0], len(entries)), dtype=np.float32)
        scale = self._inv_scale
        for j, col in enumerate(entries):  # column writes: faster than np.stack + astype
            out[:, j] = col if scale is None else col * scale[j]
        # Diverged (or noisy) rows: keep the observation finite and inside the space. Only
        # diverged rows can hold NaN; noise can push any row past a bound. (Bounds tiled to
        # (N, 2m+4): np.clip against (2m+4,) broadcasts slowly.)
        if self._noisy:
            np.minimum(out, self._obs_high_rows[:len(out)], out=out)
            np.maximum(out, self._obs_low_rows[:len(out)], out=out)
        if diverged is not None and diverged.any():
            high, r = self._obs_high, np.flatnonzero(diverged)
            out[r] = np.clip(np.nan_to_num(out[r], nan=0.0), -high, high)
        return out

    # --- rendering ------------------------------------------------------------------------
    def _record(self, info: dict[str, Any], idx: np.ndarray, reset: bool = False) -> None:
        self._frames.record(info, idx, reset)
        if self.render_mode == "human":
            self.render()

    def _row_plant(self, i: int) -> Any:
        """Sub-environment i's plant in this episode."""
        return self._envs[i].plant if self._envs is not None else self._rows.plant(i)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Frames of sub-environments 0..render_envs-1 (:mod:`predef_env.vector_render`).

        Reads state only.

        Returns:
            ``"rgb_array"``: a tuple of uint8 (H, W, 3) frames; ``"human"``: None (they are
            shown in a grid, also after every reset and step); no render mode: None.
        """
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: pass render_mode='rgb_array' to "
                            "the vector env (gym.make_vec(..., render_mode='rgb_array'))")
            return None
        return self._frames.render(self._row_plant)

    def close_extras(self, **kwargs: Any) -> None:
        """Close the render window, if one is open."""
        if self._frames is not None:
            self._frames.close()

    def resolved_config(self) -> dict[str, Any]:
        """The template single env's resolved config plus num_envs and the autoreset mode.

        Returns:
            :meth:`QuantizedElectromechEnv.resolved_config` with ``num_envs``,
            ``autoreset_mode``, ``max_episode_steps`` and ``backend`` added.
        """
        out = self._env.resolved_config()
        out["num_envs"] = self.num_envs
        out["autoreset_mode"] = self._autoreset_mode.value
        out["max_episode_steps"] = self.max_episode_steps
        out["backend"] = self.backend
        return out
