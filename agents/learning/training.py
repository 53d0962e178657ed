"""Stable-Baselines3 trainers (PPO, SAC, TD3), pure and residual, and loading them back.

``predef train --algo {ppo,sac,td3} [--residual] [--config configs/train/ALGO.yaml]
--timesteps N --seed S --out DIR`` calls :func:`train`; the evaluation harness loads a run
directory with :func:`agents.learning.loader.load_policy_dir`, which returns a
:class:`~agents.policy.Policy` on *raw* observations. Config loading is
:mod:`agents.learning.config`, the wrapped environments :mod:`agents.learning.envs`, the
models :mod:`agents.learning.model`, the callbacks :mod:`agents.learning.callbacks`.

The training stack (``n_envs`` rows of one batched vector env,
:func:`agents.learning.vec_envs.build_vec_env`)::

    QuantizedElectromechVectorEnv(n_envs, run config env + env_overrides)  raw obs, u in rad/s^3
      -> SB3VecEnvAdapter                                        an SB3 VecEnv (same-step resets)
      -> VecResidualAction(base, scale)   [--residual]           a in [-1, 1]: u = u_base + scale a
         or VecRescaleAction(u_limit)     [from scratch]         a in [-1, 1]: u = u_limit a
      -> VecSelectObservation(drop obs_exclude)                  default drops t / T_j
      -> VecMonitor -> VecNormalize(obs, reward as configured)

``scale`` and ``u_limit`` are rad/s^3; on an env whose action is a supply fraction (the RL
ids) the wrappers divide them by its u_max (:func:`~agents.learning.residual.u_per_action`),
and the base controller's u_base is then a supply fraction too (the task adapter's).

The train config is read once (:func:`agents.learning.config.load_train_config`: a
:class:`~agents.learning.config.TrainConfig` holding its parsed run config). The stack is built
once, on one raw template env of the training settings
(:func:`agents.learning.envs.template_env`: spaces, features, base-controller matching);
``resolved_config.yaml`` (:func:`agents.learning.manifest.manifest`) records that env and the
stack's action layer. The per-env stack of the same wrappers
(:func:`agents.learning.envs.build_env`: ResidualActionWrapper or make_rescaled_env,
SelectObservation) gives the same observations, rewards and episode ends row by row
(tests/learning/test_vector_training.py). The EvalCallback's episodes are the
rows of one more vector env (row i plays held-out seed i at every evaluation), stepped with
a numpy copy of the actor (:class:`~agents.learning.callbacks.BatchedEvalCallback`). ``--backend
sbx`` trains sbx-rl's (JAX) PPO/SAC/TD3 on the same stack (optional extra ``sbx``;
from-scratch agents). Ctrl-C saves the model at that step as the newest checkpoint
(``checkpoints/rl_model_<steps>_steps.zip`` + VecNormalize statistics and replay buffer;
:func:`agents.learning.interrupt.save_interrupted`),
prints where, and ``predef train`` exits with 130.

Episode length: training episodes default to ``t_final`` = 25 s (2 500 steps at dt = 0.01 s),
5 s past T_j = 20 s, to get more episodes (more initial transients, the hard part) per
step; the EvalCallback and every reported number use the run config's full 40 s. So that
the shorter episodes do not leave part of the time axis unseen, the network does not get
the t / T_j entry (``obs_exclude``): the policy is time-invariant, and time-limit
truncation is bootstrapped by SB3 (``TimeLimit.truncated``), i.e. treated as an
infinite-horizon task. The residual base controller keeps its own clock (it never reads t).

Residual agents start *at* the analytic controller: the final actor layer is zero, so the
deterministic action is exactly 0 and u = u_base
(:func:`~agents.learning.model.check_zero_initial_action`); exploration noise starts small
(PPO ``log_std_init``, SAC log-std bias, TD3 action noise); ``warmup_steps`` holds the actor
fixed while the critic learns (:class:`~agents.learning.callbacks.ActorFreezeCallback`).
Off-policy residual agents use a small ``learning_starts``: SB3 fills it with *uniform*
random actions, i.e. +-scale residuals.

Files in the run directory: ``model.zip`` + ``vecnormalize.pkl`` (final), ``best_model.zip``
+ ``vecnormalize_best.pkl`` (best EvalCallback mean return), ``checkpoints/``,
``evaluations.npz`` (EvalCallback log), ``monitor/train.monitor.csv`` (VecMonitor: training episodes), ``tb/``
(TensorBoard), ``resolved_config.yaml`` (everything needed to rebuild env, wrappers and base
controller) and ``train_summary.json`` (timesteps, wall-clock, steps/s).

Fine-tuning: ``init_from: {run: DIR, which: best|final}`` in the train config starts the
networks (weights and optimiser state) and the VecNormalize observation statistics from a
finished run of the same algorithm, kind and features
(:func:`agents.learning.finetune.init_from_run`); the config's own hyperparameters,
environment and budget apply from there.

Heavy imports (torch, SB3) happen inside functions so that ``predef --help`` stays fast.
"""

from __future__ import annotations

import math
import platform
import shutil
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from agents.atomic import save_model, save_vecnormalize
from agents.learning.config import load_train_config
from agents.learning.envs import feature_names, template_env
from agents.learning.finetune import init_from_run
from agents.learning.interrupt import save_interrupted
from agents.learning.manifest import manifest
from agents.learning.model import (
    check_hyperparams,
    check_zero_initial_action,
    hyperparams,
    make_model,
)
from agents.outputs import check_run_dir, write_json, write_provenance
from predef_env.config import check_int, dump_yaml

__all__ = ["train", "init_from_run", "save_interrupted"]


def _progress_bar_available() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def train(algo: str, residual: bool = False, config_path: str | Path | None = None,
          timesteps: int | None = None, seed: int = 0, out: str | Path = "runs/rl",
          run_config: str | Path | None = None, controller: str | Path | None = None,
          env_overrides: Mapping[str, Any] | None = None,
          overrides: Mapping[str, Any] | None = None, progress_bar: bool = True,
          verbose: int = 0, resume: bool = False, backend: str = "sb3",
          callback_after_eval: Any = None, overwrite: bool = False,
          on_checkpoint: Any = None) -> dict[str, Any]:
    """Train one agent and save everything into ``out``; returns the train summary.

    Args:
        algo: "ppo", "sac" or "td3".
        residual: learn u = u_base + scale a on top of the analytic controller (else u = u_limit a).
        config_path: train YAML (default ``configs/train/ALGO.yaml``).
        timesteps: environment steps (default the YAML's ``n_timesteps``).
        seed: the one seed: python/numpy/torch (``set_random_seed``), the model, env i gets
            seed + i; EvalCallback episodes use the YAML's held-out ``eval.seeds``.
        out: run directory.
        run_config: replaces the YAML's run config.
        controller: replaces the YAML's base-controller spec (residual agents).
        env_overrides: env settings on top of the YAML's (e.g. ``{"v0_max": 24.0}``); they
            apply to the training and the evaluation environments.
        overrides: dotted train-config keys, e.g. ``{"hyperparams.learning_rate": 1e-3}``.
        progress_bar: SB3's tqdm/rich bar (silently off if either is missing).
        backend: "sb3" (Stable-Baselines3, torch; the default) or "sbx" (sbx-rl, the JAX
            port with the same API: the optional extra ``sbx``; from-scratch agents only).
        resume: continue from the newest checkpoint in ``out/checkpoints`` (model,
            VecNormalize statistics, replay buffer; :mod:`agents.learning.checkpoints`) up to
            ``timesteps`` in all; a fresh run where there is none.
        callback_after_eval: an SB3 callback run after each EvalCallback evaluation (its
            ``parent`` is the EvalCallback; returning False stops training), e.g. a tuning
            trial's pruning report.
        overwrite: replace an ``out`` that already holds files (without it, and without
            ``resume``, such an ``out`` is refused before anything is built).
        on_checkpoint: called with each complete :class:`~agents.learning.checkpoints.Checkpoint`
            (e.g. a sweep uploading it to its artifact store).

    Every setting (train config keys, hyperparameters, ``timesteps`` >= 1, the run
    directory) is checked before training starts. ``model.zip`` and ``train_summary.json``
    (written last) appear only when training completes; an interrupted run leaves only
    ``checkpoints/`` (continue it with ``resume``).

    Returns:
        The train summary, as written to ``out/train_summary.json`` (the resolved config,
        env steps run, wall time, the best and final evaluations).

    Raises:
        ConfigError: a bad setting or run directory, found before anything is built.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.learning.callbacks import (
        ActorFreezeCallback,
        BatchedEvalCallback,
        SaveVecNormalizeOnBest,
    )
    from agents.learning.checkpoints import (
        PrunedCheckpointCallback,
        continue_schedules,
        latest_checkpoint,
        restore_eval_log,
        resume_model,
    )
    from agents.learning.model import algo_class
    from agents.learning.vec_envs import VecFixedSeeds, action_wrapper, build_vec_env

    started = time.time()
    cfg = load_train_config(algo, config_path, overrides, run_config=run_config,
                            controller=controller, env_overrides=env_overrides)
    timesteps = check_int("timesteps", timesteps if timesteps is not None else cfg.n_timesteps, 1)
    check_hyperparams(cfg, residual, backend)
    out = Path(out)
    if not resume:
        _prepare_run_dir(out, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.torch_threads)
    set_random_seed(seed)  # python random, numpy, torch: the one place seeds are set

    n_envs = cfg.n_envs
    hp = hyperparams(cfg, residual)
    gamma = float(hp.get("gamma", 0.99))
    norm = cfg.normalize
    ckpt = latest_checkpoint(out) if resume else None
    (out / "monitor").mkdir(exist_ok=True)  # VecMonitor: one CSV per (resumed) segment
    monitor = out / "monitor" / ("train" if ckpt is None else f"train_from_{ckpt.steps}")
    # the one raw env of the training settings: the stack's spaces, features and base
    # controller matching, and what resolved_config.yaml records
    template = template_env(cfg)
    train_stack = build_vec_env(cfg, residual, n_envs, monitor_file=str(monitor), template=template)
    train_stack.seed(seed)  # row i gets seed + i (as make_vec_env)
    venv = VecNormalize(train_stack, gamma=gamma, norm_obs=norm.norm_obs, norm_reward=norm.norm_reward,
                        clip_obs=norm.clip_obs, clip_reward=norm.clip_reward)

    ev = cfg.eval
    eval_seeds, n_eval = ev.episode_seeds, ev.episodes
    # One row per evaluation episode, stepped together (one batched predict per step); row i
    # plays held-out seed i at every evaluation.
    eval_env = VecFixedSeeds(build_vec_env(cfg, residual, n_eval, evaluation=True),
                             [eval_seeds[i % len(eval_seeds)] for i in range(n_eval)])
    eval_env = VecNormalize(eval_env, training=False, norm_obs=norm.norm_obs, norm_reward=False,
                            clip_obs=norm.clip_obs, gamma=gamma)

    tb_dir = str(out / "tb")
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        tb_dir = None
    if ckpt is not None:
        model = resume_model(algo_class(algo, backend), ckpt, venv, tb_dir, verbose)
    else:
        model = make_model(cfg, residual, venv, seed, tb_dir, verbose, backend)
    initial_action = check_zero_initial_action(model) if residual and ckpt is None else None
    if residual and ckpt is None and cfg.residual.zero_init and initial_action != 0.0:
        raise RuntimeError(f"residual agent's initial deterministic action is {initial_action}, not 0")
    if cfg.init_from is not None and ckpt is None:  # fine-tune: a resumed run has its own weights
        init_from_run(model, venv, cfg.init_from, cfg.algo, residual,
                      feature_names(cfg, template, residual)[0])

    eval_freq = max(ev.freq // n_envs, 1)
    plateau = None
    if ev.plateau_fraction:  # a run ends when its eval curve is flat that long
        from agents.learning.callbacks import StopOnPlateau

        plateau = StopOnPlateau(int(float(ev.plateau_fraction) * timesteps), after=callback_after_eval,
                                min_steps=int(ev.plateau_min_steps or 0))
        callback_after_eval = plateau
    callbacks = [
        BatchedEvalCallback(eval_env, n_eval_episodes=n_eval, eval_freq=eval_freq, log_path=str(out),
                     best_model_save_path=str(out), deterministic=True, verbose=0,
                     callback_on_new_best=SaveVecNormalizeOnBest(
                         str(out / "vecnormalize_best.pkl")),
                     callback_after_eval=callback_after_eval),
        PrunedCheckpointCallback(save_freq=max(cfg.checkpoint_freq // n_envs, 1),
                                 save_path=str(out / "checkpoints"), save_vecnormalize=True,
                                 save_replay_buffer=True, keep=cfg.checkpoint_keep,
                                 on_save=on_checkpoint),
    ]
    if ckpt is not None:
        restore_eval_log(callbacks[0], out, ckpt.steps)
        continue_schedules(callbacks, ckpt.steps, n_envs)  # evaluations at the same step counts
    warmup = cfg.residual.warmup_steps if residual else 0
    if warmup > 0:
        callbacks.append(ActorFreezeCallback(warmup))

    resolved = manifest(cfg, residual, timesteps, seed, template, action_wrapper(train_stack), hp,
                        backend)
    dump_yaml(resolved, out / "resolved_config.yaml")
    bar = bool(progress_bar) and _progress_bar_available()
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=max(timesteps - model.num_timesteps, 0),
                    callback=CallbackList(callbacks), progress_bar=bar, reset_num_timesteps=ckpt is None,
                    tb_log_name=f"{algo}{'_residual' if residual else ''}_s{seed}")
    except KeyboardInterrupt:  # Ctrl-C: keep what was learned, say where, stop
        where = save_interrupted(model, out)
        print(f"\ninterrupted at {model.num_timesteps} env steps; last checkpoint saved to {where}",
              file=sys.stderr, flush=True)
        raise
    wall = time.perf_counter() - t0
    save_model(model, out / "model.zip")  # agents.atomic: complete or absent
    save_vecnormalize(venv, out / "vecnormalize.pkl")
    summary = {"algo": algo, "residual": residual, "seed": seed, "timesteps": int(model.num_timesteps),
               "timesteps_requested": timesteps, "wall_clock_s": wall,
               "stopped_by": "plateau" if plateau is not None and plateau.stopped_at is not None
               else "budget",
               "steps_per_s": (model.num_timesteps - (ckpt.steps if ckpt else 0)) / wall
               if wall > 0 else math.nan,
               "initial_max_abs_action": initial_action, "n_envs": n_envs, "backend": backend,
               "resumed_from_steps": ckpt.steps if ckpt is not None else None,
               "torch_threads": cfg.torch_threads, "platform": platform.platform()}
    write_provenance(out, resolved, started)
    write_json(summary, out / "train_summary.json")  # last: the run is complete
    venv.close()
    eval_env.close()
    return summary


def _prepare_run_dir(out: Path, overwrite: bool) -> None:
    """Refuse an ``out`` that holds files unless ``overwrite``; with it, empty ``out`` now.

    Training writes in place (checkpoints must survive an interruption, for ``resume``),
    so completeness is marked by ``train_summary.json``, written last.
    """
    check_run_dir(out, overwrite)
    if overwrite and out.is_dir():
        for child in out.iterdir():
            shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()
