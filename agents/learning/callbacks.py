"""Stable-Baselines3 callbacks of :func:`agents.learning.training.train` (import SB3 and torch).

* :class:`ActorFreezeCallback`: the residual actor stays fixed for ``warmup_steps`` while
  the critic learns on the base controller's data.
* :class:`SaveVecNormalizeOnBest`: the VecNormalize statistics saved beside each new
  ``best_model.zip`` (a child of ``EvalCallback(callback_on_new_best=...)``).
* :class:`StopOnPlateau`: training ends when the best evaluation return has not improved
  for a given number of env steps (issue 12: "flat for a fifth of its budget"); chained
  after the trial report in ``EvalCallback(callback_after_eval=...)``.
* :class:`ReportToTrial`: each evaluation's mean return reported to an Optuna trial, training
  stopped when the trial is pruned (a child of ``EvalCallback(callback_after_eval=...)``).

Both override only SB3's underscore hooks. This module imports SB3 at the top; the training
code reaches it lazily (inside :func:`~agents.learning.training.train`), and
``agents.learning.ActorFreezeCallback`` resolves through the package's name table.
"""

from __future__ import annotations

import torch
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["ActorFreezeCallback", "SaveVecNormalizeOnBest", "ReportToTrial", "StopOnPlateau"]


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
            vn.save(self.path)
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
    the env step at which the plateau ended the run (None while it has not).
    """

    def __init__(self, patience_steps: int, after: BaseCallback | None = None, verbose: int = 0):
        super().__init__(verbose)
        self.patience_steps = int(patience_steps)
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
        if self.num_timesteps - self.best_step >= self.patience_steps:
            self.stopped_at = self.num_timesteps
            if self.verbose:
                print(f"plateau: no better evaluation for {self.num_timesteps - self.best_step} "
                      f"env steps; stopped at {self.num_timesteps}")
            return False
        return True
