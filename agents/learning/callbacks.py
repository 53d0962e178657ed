"""Stable-Baselines3 callbacks of :func:`agents.learning.training.train` (import SB3 and torch).

* :class:`BatchedEvalCallback`: SB3's ``EvalCallback`` whose evaluation steps one episode per
  row of the evaluation VecEnv with the float64 numpy actor of
  :func:`agents.learning.loader.deterministic_actor` (same results as ``evaluate_policy``).
* :class:`ActorFreezeCallback`: the residual actor stays fixed for ``warmup_steps`` while
  the critic learns on the base controller's data.
* :class:`SaveVecNormalizeOnBest`: the VecNormalize statistics saved beside each new
  ``best_model.zip`` (a child of ``EvalCallback(callback_on_new_best=...)``).
* :class:`StopOnPlateau`: training ends when the best evaluation return has not improved
  for a given number of env steps ("flat for a fifth of its budget"); chained
  after the trial report in ``EvalCallback(callback_after_eval=...)``.
* :class:`ReportToTrial`: each evaluation's mean return reported to an Optuna trial, training
  stopped when the trial is pruned (a child of ``EvalCallback(callback_after_eval=...)``).

They override only SB3's underscore hooks. This module imports SB3 at the top; the training
code reaches it lazily (inside :func:`~agents.learning.training.train`), and
``agents.learning.ActorFreezeCallback`` resolves through the package's name table.
"""

from __future__ import annotations

import os

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import (
    VecMonitor,
    is_vecenv_wrapped,
    sync_envs_normalization,
)

from agents.atomic import save_model, save_vecnormalize, savez

__all__ = ["BatchedEvalCallback", "ActorFreezeCallback", "SaveVecNormalizeOnBest", "ReportToTrial",
           "StopOnPlateau"]


class BatchedEvalCallback(EvalCallback):
    """SB3's ``EvalCallback`` with a fast evaluation: all episodes at once, numpy actor.

    With one evaluation episode per row of ``eval_env`` (``n_eval_episodes ==
    eval_env.num_envs``, as :func:`~agents.learning.training.train` builds it), deterministic
    actions and an SB3 MLP policy, each evaluation copies the actor's weights once
    (:func:`~agents.learning.loader.deterministic_actor`, float64) and steps the rows together
    until each has ended one episode: the episode returns and lengths of ``evaluate_policy``
    (VecMonitor's ``info["episode"]``, else the summed rewards), in the same order, without
    its per-step torch ``predict`` (most of an evaluation's time for a few rows). Everything
    after the episodes is SB3's: ``evaluations.npz`` (timesteps, results, ep_lengths,
    successes), ``last_mean_reward``, ``best_mean_reward``, ``best_model.zip``,
    ``callback_on_new_best`` and then ``callback_after_eval`` (its return value stops
    training). Other cases (sbx models, stochastic evaluation, other episode counts) use
    SB3's own evaluation.
    """

    def _on_step(self) -> bool:
        if not (self.eval_freq > 0 and self.n_calls % self.eval_freq == 0):
            return True
        actor = self._actor()
        if actor is None:
            return super()._on_step()
        if self.model.get_vec_normalize_env() is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        self._is_success_buffer = []
        episode_rewards, episode_lengths = self.evaluate(actor)
        if self.log_path is not None:
            self.evaluations_timesteps.append(self.num_timesteps)
            self.evaluations_results.append(episode_rewards)
            self.evaluations_length.append(episode_lengths)
            kwargs = {}
            if self._is_success_buffer:
                self.evaluations_successes.append(self._is_success_buffer)
                kwargs = {"successes": self.evaluations_successes}
            savez(self.log_path, timesteps=self.evaluations_timesteps,  # complete or absent
                  results=self.evaluations_results, ep_lengths=self.evaluations_length, **kwargs)
        mean_reward, mean_length = float(np.mean(episode_rewards)), float(np.mean(episode_lengths))
        self.last_mean_reward = mean_reward
        if self.verbose >= 1:
            print(f"Eval num_timesteps={self.num_timesteps}, episode_reward={mean_reward:.2f} "
                  f"+/- {np.std(episode_rewards):.2f}")
        self.logger.record("eval/mean_reward", mean_reward)
        self.logger.record("eval/mean_ep_length", mean_length)
        if self._is_success_buffer:
            self.logger.record("eval/success_rate", float(np.mean(self._is_success_buffer)))
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)
        continue_training = True
        if mean_reward > self.best_mean_reward:
            if self.verbose >= 1:
                print("New best mean reward!")
            if self.best_model_save_path is not None:
                save_model(self.model, os.path.join(self.best_model_save_path, "best_model.zip"))
            self.best_mean_reward = mean_reward
            if self.callback_on_new_best is not None:
                continue_training = self.callback_on_new_best.on_step()
        if self.callback is not None:
            continue_training = continue_training and self._on_event()
        return continue_training

    def _actor(self):
        """The numpy/float64 actor of the model now, or None where SB3's evaluation applies."""
        if (not self.deterministic or self.render or self.n_eval_episodes != self.eval_env.num_envs
                or not isinstance(getattr(self.model, "policy", None), torch.nn.Module)):
            return None
        from agents.learning.loader import deterministic_actor

        try:
            return deterministic_actor(self.model)
        except AttributeError:  # not a PPO/A2C/SAC/TD3 policy
            return None

    def evaluate(self, actor) -> tuple[list[float], list[int]]:
        """One episode per row of ``eval_env`` with ``actor``: (returns, lengths) in the order
        the episodes end (rows in index order within a step), as ``evaluate_policy``.

        The stack is stepped through :func:`~agents.learning.vec_envs.step_maps` where it
        applies (no per-row infos; VecMonitor's float32 returns summed here), else itself.
        """
        from agents.learning.vec_envs import step_maps

        env = self.eval_env
        n = env.num_envs
        space = env.action_space
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        squash = bool(getattr(self.model.policy, "squash_output", False))
        maps = step_maps(env)
        monitored = maps.monitored if maps is not None else is_vecenv_wrapped(env, VecMonitor)
        # VecMonitor sums float32 rewards in float32 (its info["episode"]["r"])
        returns = np.zeros(n, dtype=np.float32 if maps is not None and monitored else np.float64)
        lengths = np.zeros(n, dtype=np.int32)
        finished = np.zeros(n, dtype=bool)
        episode_rewards: list[float] = []
        episode_lengths: list[int] = []
        obs = env.reset()
        while not finished.all():
            a = actor(obs).reshape((n, *space.shape))
            # policy.predict's map onto the action space: unscale (squashed) or clip (as
            # np.clip, which spends microseconds more per call on it)
            a = low + 0.5 * (a + 1.0) * (high - low) if squash else np.minimum(np.maximum(a, low), high)
            if maps is not None:
                obs, rewards, dones = maps.step(a)
                infos = None
            else:
                obs, rewards, dones, infos = env.step(a)
            returns += rewards
            lengths += 1
            if not dones.any():
                continue
            for i in np.flatnonzero(dones & ~finished).tolist():
                ret, length = returns[i], lengths[i]
                if infos is not None:
                    info = infos[i]
                    if info.get("is_success") is not None:
                        self._is_success_buffer.append(info["is_success"])
                    if monitored:
                        if "episode" not in info:  # not a true episode end (as SB3)
                            continue
                        ret, length = info["episode"]["r"], info["episode"]["l"]
                episode_rewards.append(ret)
                episode_lengths.append(length)
                finished[i] = True
            returns[dones], lengths[dones] = 0.0, 0
        return episode_rewards, episode_lengths


class ActorFreezeCallback(BaseCallback):
    """Hold the actor fixed for the first ``warmup_steps`` environment steps (critic
    warm-up): its parameters get ``requires_grad = False``, so the optimiser skips them
    while the critic (SAC/TD3) or value head (PPO) trains on the base policy's data."""

    def __init__(self, warmup_steps: int, verbose: int = 0):
        super().__init__(verbose)
        self.warmup_steps = int(warmup_steps)
        self.frozen = False

    def actor_parameters(self) -> list[torch.nn.Parameter]:
        policy = self.model.policy
        if hasattr(policy, "action_net"):  # PPO: policy MLP, action head and log-std
            params = list(policy.mlp_extractor.policy_net.parameters())
            params += list(policy.action_net.parameters())
            if isinstance(getattr(policy, "log_std", None), torch.nn.Parameter):
                params.append(policy.log_std)
            return params
        return list(policy.actor.parameters())  # SAC / TD3 (target actor follows by polyak)

    def _set(self, frozen: bool) -> None:
        for p in self.actor_parameters():
            p.requires_grad_(not frozen)
        self.frozen = frozen
        self.logger.record("train/actor_frozen", float(frozen))

    def _on_training_start(self) -> None:
        if self.warmup_steps > 0:
            self._set(True)

    def _on_step(self) -> bool:
        if self.frozen and self.num_timesteps >= self.warmup_steps:
            self._set(False)
        return True

    def _on_rollout_end(self) -> None:  # PPO trains right after the rollout
        if self.frozen and self.num_timesteps >= self.warmup_steps:
            self._set(False)

class SaveVecNormalizeOnBest(BaseCallback):
    """Save the training VecNormalize beside ``best_model.zip`` each time it is written."""

    def __init__(self, path: str):
        super().__init__(0)
        self.path = path

    def _on_step(self) -> bool:
        vn = self.model.get_vec_normalize_env()
        if vn is not None:
            save_vecnormalize(vn, self.path)
        return True


class ReportToTrial(BaseCallback):
    """Report each EvalCallback mean return to an Optuna trial; stop training when it is pruned.

    Pass as ``EvalCallback(callback_after_eval=...)`` (``train(callback_after_eval=...)``):
    ``self.parent`` is the EvalCallback. Report ``k`` (k = 0, 1, ...) is the k-th evaluation's
    mean return; :attr:`pruned` tells the objective to raise ``optuna.TrialPruned``.
    """

    def __init__(self, trial, verbose: int = 0):
        super().__init__(verbose)
        self.trial = trial
        self.n_reports = 0
        self.last_value: float | None = None
        self.pruned = False

    def _on_step(self) -> bool:
        value = float(self.parent.last_mean_reward)
        self.trial.report(value, self.n_reports)
        self.n_reports += 1
        self.last_value = value
        if self.trial.should_prune():
            self.pruned = True
            return False
        return True


class StopOnPlateau(BaseCallback):
    """Stop when the parent EvalCallback's best mean return is older than ``patience_steps``.

    A child of ``EvalCallback(callback_after_eval=...)``: after each evaluation it compares
    the parent's ``best_mean_reward`` with the best seen so far; an improvement resets the
    clock (in env steps, ``model.num_timesteps``). ``after`` (another after-eval callback,
    e.g. :class:`ReportToTrial`) runs first and can stop training itself. ``stopped_at`` is
    the env step at which the plateau ended the run (None while it has not). ``min_steps``: no
    stop before that many env steps (a run whose curve is flat at the bottom because it has not
    started learning yet gets that long).
    """

    def __init__(self, patience_steps: int, after: BaseCallback | None = None, verbose: int = 0,
                 min_steps: int = 0):
        super().__init__(verbose)
        self.patience_steps = int(patience_steps)
        self.min_steps = int(min_steps)
        self.after = after
        self.best = -float("inf")
        self.best_step = 0
        self.stopped_at: int | None = None

    def _init_callback(self) -> None:
        if self.after is not None:
            self.after.parent = self.parent
            self.after.init_callback(self.model)

    def _on_step(self) -> bool:
        if self.after is not None and not self.after.on_step():
            return False
        best = float(self.parent.best_mean_reward)
        if best > self.best:
            self.best, self.best_step = best, self.num_timesteps
        if (self.num_timesteps - self.best_step >= self.patience_steps
                and self.num_timesteps >= self.min_steps):
            self.stopped_at = self.num_timesteps
            if self.verbose:
                print(f"plateau: no better evaluation for {self.num_timesteps - self.best_step} "
                      f"env steps; stopped at {self.num_timesteps}")
            return False
        return True
