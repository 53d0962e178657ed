"""SB3VecEnvAdapter: a Gymnasium vector env as a Stable-Baselines3 ``VecEnv``.

Imports Stable-Baselines3 (and so torch, a second or more) at the top, so ``import
predef_env`` does not import this module: ``from predef_env import SB3VecEnvAdapter`` loads
it on first use (the package's lazy name-to-module table, as ``gymnasium.wrappers`` does).

SB3 semantics: an ended sub-environment is reset in the same step; its last observation is
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` is ``truncated
and not terminated``; ``reset_infos[i]`` holds the reset info. It works with any Gymnasium
vector env in ``SAME_STEP`` or ``DISABLED`` autoreset mode, and switches a
:class:`~predef_env.vector.QuantizedElectromechVectorEnv` in ``NEXT_STEP`` mode to
``SAME_STEP``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from predef_env.vector import QuantizedElectromechVectorEnv

__all__ = ["SB3VecEnvAdapter"]


class SB3VecEnvAdapter(VecEnv):
    """A Gymnasium vector env as a Stable-Baselines3 ``VecEnv``.

    SB3 semantics: an ended sub-environment is reset in the same step; its last observation
    is ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` is
    ``truncated and not terminated`` (set for every sub-environment, as DummyVecEnv).
    ``infos[i]`` holds the sub-environment's step info (the final one when it ended);
    reset infos go to ``reset_infos``.

    Args:
        vector_env: a Gymnasium vector env in ``SAME_STEP`` or ``DISABLED`` autoreset mode;
            a :class:`QuantizedElectromechVectorEnv` in ``NEXT_STEP`` mode is switched to
            ``SAME_STEP`` (the adapter owns it).
        info_keys: info keys copied into each ``infos[i]`` (None: all of them; ``()`` is the
            fastest: an unwrapped :class:`QuantizedElectromechVectorEnv` then builds no step
            infos, its ``step_infos`` False).
    """

    def __init__(self, vector_env: gym.vector.VectorEnv, info_keys: Sequence[str] | None = None):
        self.venv = vector_env
        base = vector_env.unwrapped
        mode = vector_env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if isinstance(base, QuantizedElectromechVectorEnv) and mode is AutoresetMode.NEXT_STEP:
            base.autoreset_mode = AutoresetMode.SAME_STEP
            mode = AutoresetMode.SAME_STEP
        if mode not in (AutoresetMode.SAME_STEP, AutoresetMode.DISABLED):
            raise ValueError("SB3VecEnvAdapter needs autoreset_mode SAME_STEP or DISABLED, "
                             f"got {mode}")
        self._mode = mode
        # A wrapper around the vector env may read its infos: only a bare one skips them.
        bare = vector_env is base and isinstance(base, QuantizedElectromechVectorEnv)
        self._bare = base if bare else None
        self.info_keys = info_keys
        self._actions: np.ndarray | None = None
        super().__init__(vector_env.num_envs, vector_env.single_observation_space,
                         vector_env.single_action_space)

    @property
    def info_keys(self) -> tuple[str, ...] | None:
        """Info keys copied into each ``infos[i]`` (None: all of them)."""
        return self._info_keys

    @info_keys.setter
    def info_keys(self, keys: Sequence[str] | None) -> None:
        self._info_keys = None if keys is None else tuple(keys)
        if self._bare is not None:
            self._bare.step_infos = self._info_keys != ()

    def _info_list(self, info: dict[str, Any], source: dict[str, Any] | None = None,
                   rows: np.ndarray | None = None) -> list[dict[str, Any]]:
        if self.info_keys == ():
            return [{} for _ in range(self.num_envs)]
        keys = [k for k in info if not k.startswith("_") and k not in ("final_obs", "final_info")]
        if self.info_keys is not None:
            keys = [k for k in keys if k in self.info_keys]
        if not keys:
            return [{} for _ in range(self.num_envs)]
        cols = [np.asarray(info[k]).tolist() for k in keys]
        out = [dict(zip(keys, vals)) for vals in zip(*cols)]
        if source is not None and rows is not None:  # final infos of ended rows
            for key in keys:
                if key in source:
                    for i in rows.tolist():
                        out[i][key] = np.asarray(source[key])[i].item()
        return out

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        opts = self._options
        if all(not o for o in opts):
            options = None
        elif all(o == opts[0] for o in opts):
            options = dict(opts[0])
        else:
            raise NotImplementedError("per-environment reset options must be equal for all "
                                      "sub-environments")
        obs, info = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = self._info_list(info)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        done = terminated | truncated
        rows = np.flatnonzero(done)
        if self._mode is AutoresetMode.SAME_STEP:
            if rows.size:
                infos = self._info_list(info, info["final_info"], rows)
                reset_info = self._info_list(info)
                for i in rows.tolist():
                    infos[i]["terminal_observation"] = info["final_obs"][i]
                    self.reset_infos[i] = reset_info[i]
            else:
                infos = self._info_list(info)
        else:  # DISABLED: reset the ended rows here
            infos = self._info_list(info)
            if rows.size:
                final = obs.copy()
                obs, rinfo = self.venv.reset(options={"reset_mask": done})
                reset_info = self._info_list(rinfo)
                for i in rows.tolist():
                    infos[i]["terminal_observation"] = final[i]
                    self.reset_infos[i] = reset_info[i]
        for row, flag in zip(infos, (truncated & ~terminated).tolist()):
            row["TimeLimit.truncated"] = flag
        return obs, np.asarray(reward, dtype=np.float32), done, infos

    def step_arrays(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step as :meth:`step` without the per-row ``infos``: (obs, rewards float32, dones).

        Ended rows are reset in the step (their terminal observations are not returned), as
        in :meth:`step_wait`; for callers that read no infos (a batched evaluation).
        """
        obs, reward, terminated, truncated, info = self.venv.step(actions)
        done = terminated | truncated
        if done.any():
            if self._mode is not AutoresetMode.SAME_STEP:  # DISABLED: reset the ended rows here
                obs, info = self.venv.reset(options={"reset_mask": done})
            reset_info = self._info_list(info)
            for i in np.flatnonzero(done).tolist():
                self.reset_infos[i] = reset_info[i]
        return obs, np.asarray(reward, dtype=np.float32), done

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute, once per index (sub-environments share one object)."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the vector env (for all sub-environments at once)."""
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of the vector env once; its result is repeated per index."""
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
                       ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """The vector env's frames (its ``render()``; SB3's ``render`` tiles them)."""
        if self.render_mode != "rgb_array":
            warnings.warn(f"The render mode is {self.render_mode}, but get_images needs "
                          "'rgb_array' (pass render_mode='rgb_array' to the vector env)", stacklevel=2)
            return [None for _ in range(self.num_envs)]
        return list(self.venv.render())
