"""Hyperparameter tuning with Optuna: ``predef tune`` (hyperparameters checked by agents.learning.model).

``predef tune --algo {ppo,sac,td3} [--residual] [--env ID] --trials N --timesteps T --study NAME
[--storage URL] --out DIR`` calls :func:`tune`. Every worker that runs the same command on the
same storage joins the study (:mod:`agents.learning._storage`: no ``--storage`` = the local
journal file ``DIR/study.log``; ``postgresql://...`` = one study for workers on many
machines). Each worker runs ``N`` trials. A trial samples the algorithm's table in
:data:`~agents.learning.search_spaces.SEARCH_SPACES` (rl_zoo3's ``hyperparams_opt.py`` style:
one function per algorithm returning dotted train-config overrides), trains ``T`` env steps with
:func:`~agents.learning.training.train` into ``DIR/trials/<number>/``, reports the mean
EvalCallback return after each of ``--n-evaluations`` evaluations
(:class:`~agents.learning.callbacks.ReportToTrial`) so the pruner (:data:`PRUNERS`, median by
default) can stop it, and returns the last one. Sampler: :data:`SAMPLERS` (TPE by default;
the tables and the search spaces are in :mod:`agents.learning.search_spaces`).

Written: ``DIR/study.log`` (local storage), ``DIR/trials/<n>/`` (run directories),
``DIR/best_config.yaml`` and the tuned train config (default
``DIR/<algo>[_residual[_<base>]]_<task>.yaml``, or ``--config-out``): the algorithm's train YAML
with the best trial's values set, loadable by ``predef train --config``. Both are rewritten
whenever a trial beats the best (an Optuna ``(study, trial)`` callback).

Bad input (a :class:`~predef_env.config.ConfigError`, exit 2, nothing written): ``--trials`` or
``--timesteps`` <= 0, an unknown ``--env`` id, a hyperparameter that the algorithm's class does
not take (:func:`check_hyperparams`, before any env is built), an unreachable storage, a study
of the same name made for another algorithm, residual flag, task or budget.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from agents.learning._storage import LOCAL_STUDY_FILE, normalise_url, open_storage, open_study
from agents.learning.config import TrainConfig, load_train_config, set_dotted
from agents.learning.search_spaces import PRUNERS, SAMPLERS, SEARCH_SPACES, probe_space
from agents.outputs import dumps_json
from agents.paths import CONFIG_DIR, rel_path
from predef_env.config import ConfigError, dump_yaml, load_yaml

__all__ = ["tune", "SEARCH_SPACES", "SAMPLERS", "PRUNERS", "TASK_RUN_CONFIGS", "task_run_config",
           "check_hyperparams", "tuned_config_name"]

# --env ID -> run config (env_id + the paper controller as base; configs/tasks/)
TASK_RUN_CONFIGS: dict[str, Path] = {
    f"predef_env/{name}": CONFIG_DIR / "tasks" / f"{name}.yaml"
    for name in ("QuantizedElectromech-v0", "QuantizedElectromechRL-v0", "QuantizedElectromechRL-Robust-v0")
}


def task_run_config(env_id: str) -> Path:
    """The run config of a registered task id (ConfigError naming the ids for another)."""
    if env_id not in TASK_RUN_CONFIGS:
        raise ConfigError(f"--env must be one of {sorted(TASK_RUN_CONFIGS)}, got {env_id!r}")
    return TASK_RUN_CONFIGS[env_id]


# --- checks --------------------------------------------------------------------------------------


def check_hyperparams(algo: str, cfg: TrainConfig, extra: Mapping[str, Any] | None = None) -> None:
    """:func:`agents.learning.model.check_hyperparams` of a train config for both agents.

    ``extra`` (dotted keys such as a search space's ``hyperparams.gamma``) is applied first
    (:meth:`~agents.learning.config.TrainConfig.with_overrides`: checked as on loading); then
    the scratch and the residual agent's hyperparameters are each checked (names against the
    SB3 class, known ranges). Builds no environment.
    """
    from agents.learning.model import check_hyperparams as check_agent_hyperparams

    if cfg.algo != algo:
        raise ConfigError(f"train config {cfg.config_path} is for algo {cfg.algo!r}, not {algo!r}")
    if extra:
        cfg = cfg.with_overrides(extra)
    for residual in (False, True):
        check_agent_hyperparams(cfg, residual)


def _positive(name: str, value: int) -> int:
    if int(value) <= 0:
        raise ConfigError(f"{name} must be a positive integer, got {value}")
    return int(value)


def tuned_config_name(algo: str, residual: bool, env_id: str | None, controller: str | Path | None) -> str:
    """``<algo>[_residual[_<base>]]_<task>.yaml`` (task: id without namespace, or ``default`` =
    the train YAML's run config): the tuned config's file name, inside ``--out`` unless
    ``--config-out`` names another place (the shipped ``configs/train/tuned/`` files carry the
    same names; copying one there is a deliberate step, never a side effect of a run)."""
    task = env_id.split("/")[-1] if env_id else "default"
    name = algo + ("_residual" if residual else "")
    if residual and controller is not None:
        name += "_" + Path(controller).stem
    return f"{name}_{task}.yaml"


# --- the library function ------------------------------------------------------------------------
def tune(algo: str, trials: int, timesteps: int, study: str, out: str | Path,
         residual: bool = False, env_id: str | None = None, storage: str | None = None,
         config_path: str | Path | None = None, controller: str | Path | None = None,
         overrides: Mapping[str, Any] | None = None, n_evaluations: int = 5, seed: int = 0,
         sampler: str = "tpe", pruner: str = "median", config_out: str | Path | None = None,
         callbacks: list[Callable] | None = None,
         db_outage_limit: float | None = None) -> dict[str, Any]:
    """Run ``trials`` trials of the study ``study`` in this process; returns the best so far.

    Args:
        algo: as :func:`~agents.learning.training.train`.
        trials: trials this worker runs (other workers on the same storage add theirs).
        timesteps: env steps per trial.
        study: Optuna study name; its ``predef`` user attr records algo, residual, task,
            timesteps, train config and base, and a worker asking for others is refused.
        out: folder of trial run directories (and the local study file).
        residual: as :func:`~agents.learning.training.train`.
        env_id: a registered task id (:data:`TASK_RUN_CONFIGS`); None: the train YAML's run config.
        storage: an SQLAlchemy URL (None: ``out/study.log``).
        config_path: as :func:`~agents.learning.training.train`.
        controller: as :func:`~agents.learning.training.train`.
        overrides: fixed dotted train-config keys on top of the YAML (not tuned).
        n_evaluations: EvalCallback evaluations per trial (the pruner's reports).
        seed: the training seed of every trial (and the sampler's).
        sampler: a key of :data:`SAMPLERS`.
        pruner: a key of :data:`PRUNERS`.
        config_out: the tuned train config (default ``out /`` :func:`tuned_config_name`).
        callbacks: extra Optuna ``(study, trial)`` callbacks.
        db_outage_limit: seconds a database outage of ``storage`` is ridden out before
            StorageOutageError (exit status 75; default 600 s; docs/reliability.md).

    Returns:
        ``{"study", "n_trials", "best_trial", "best_value", "best_params", "config"}``.
    """
    from agents.learning.training import train

    trials = _positive("--trials", trials)
    timesteps = _positive("--timesteps", timesteps)
    n_evaluations = _positive("--n-evaluations", n_evaluations)
    for name, value, table in (("--sampler", sampler, SAMPLERS), ("--pruner", pruner, PRUNERS)):
        if value not in table:
            raise ConfigError(f"{name} must be one of {sorted(table)}, got {value!r}")
    run_config = task_run_config(env_id) if env_id is not None else None
    overrides = dict(overrides or {})
    cfg = load_train_config(algo, config_path, overrides)
    check_hyperparams(algo, cfg)  # overrides applied by load_train_config
    space = SEARCH_SPACES[algo]
    check_hyperparams(algo, cfg, probe_space(algo, residual))
    out = Path(out)
    config_out = Path(config_out) if config_out is not None else out / tuned_config_name(
        algo, residual, env_id, controller)
    record = {"command": "tune", "algo": algo, "residual": bool(residual), "env": env_id,
              "timesteps": timesteps, "config": rel_path(cfg.config_path),
              "controller": rel_path(controller) if controller else None}
    if storage is not None:  # remote: check it before anything is written here
        store = open_storage(storage, out / LOCAL_STUDY_FILE, outage_limit=db_outage_limit)
        the_study, _ = open_study(store, study, record, sampler=SAMPLERS[sampler](seed),
                                  pruner=PRUNERS[pruner](n_evaluations))
        out.mkdir(parents=True, exist_ok=True)
    else:
        existed = (out / LOCAL_STUDY_FILE).is_file()
        if existed:
            from agents.learning._storage import check_record, existing_study

            old = existing_study(open_storage(None, out / LOCAL_STUDY_FILE), study)
            if old is not None:
                check_record(old, record)
        out.mkdir(parents=True, exist_ok=True)
        store = open_storage(None, out / LOCAL_STUDY_FILE)
        the_study, _ = open_study(store, study, record, sampler=SAMPLERS[sampler](seed),
                                  pruner=PRUNERS[pruner](n_evaluations))
    eval_freq = max(timesteps // n_evaluations, 1)

    def objective(trial: Any) -> float:
        import optuna

        from agents.learning.callbacks import ReportToTrial

        # fixed overrides are not tuned: their sampled values are dropped
        sampled = {k: v for k, v in space(trial, residual).items() if k not in overrides}
        trial.set_user_attr("overrides", sampled)
        trial.set_user_attr("worker", _worker_id())
        report = ReportToTrial(trial)
        run_dir = out / "trials" / str(trial.number)
        train(algo, residual=residual, config_path=config_path, timesteps=timesteps, seed=seed,
              out=run_dir, run_config=run_config, controller=controller,
              overrides={**overrides, **sampled, "eval.freq": eval_freq}, progress_bar=False,
              callback_after_eval=report)
        if report.pruned:
            raise optuna.TrialPruned(f"pruned after evaluation {report.n_reports}")
        if report.last_value is None:
            raise ConfigError(f"trial {trial.number} made no evaluation (timesteps {timesteps}, "
                              f"eval every {eval_freq} steps)")
        return report.last_value

    def write_best(study_: Any, trial: Any) -> None:
        _write_tuned_config(study_, algo, cfg, run_config, controller, overrides, out, config_out,
                            storage)

    the_study.optimize(objective, n_trials=trials, callbacks=[write_best, *(callbacks or [])],
                       catch=())
    return _summary(the_study, config_out)


def _worker_id() -> str:
    import os
    import socket

    return f"{socket.gethostname()}:{os.getpid()}"


def _summary(study: Any, config_out: Path) -> dict[str, Any]:
    import optuna

    done = [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]
    out: dict[str, Any] = {"study": study.study_name, "n_trials": len(study.trials),
                           "n_complete": len(done),
                           "n_pruned": sum(t.state == optuna.trial.TrialState.PRUNED for t in study.trials)}
    if done:
        best = study.best_trial
        out.update({"best_trial": best.number, "best_value": best.value, "best_params": best.params,
                    "config": str(config_out)})
    return out


def _write_tuned_config(study: Any, algo: str, cfg: TrainConfig, run_config: Path | None,
                        controller: str | Path | None, overrides: Mapping[str, Any], out: Path,
                        config_out: Path, storage: str | None) -> None:
    """The train YAML with the best trial's values (and the fixed overrides) set."""
    try:
        best = study.best_trial
    except ValueError:  # no complete trial yet
        return
    data = load_yaml(cfg.config_path)
    for dotted, value in {**overrides, **best.user_attrs.get("overrides", {})}.items():
        set_dotted(data, dotted, value)
    data["run_config"] = rel_path(run_config if run_config is not None else cfg.run_config)
    if controller is not None:
        data["controller"] = rel_path(controller)
    elif isinstance(data.get("controller"), str):
        data["controller"] = rel_path(cfg.controller)
    data["description"] = (f"{data.get('description', algo)}; tuned: study {study.study_name!r} "
                           f"trial {best.number}, mean eval return {best.value:.6g}")
    where = "" if storage is None else f" --storage {_redacted(storage)}"
    header = (f"# Tuned by predef tune (study {study.study_name}, trial {best.number} of "
              f"{len(study.trials)}, value {best.value:.6g}){where}\n"
              f"# params: {dumps_json(best.params, indent=None)}\n")
    for path in (config_out, out / "best_config.yaml"):
        path.parent.mkdir(parents=True, exist_ok=True)
        dump_yaml(data, path)
        path.write_text(header + path.read_text())


def _redacted(url: str) -> str:
    from agents.learning._storage import _redact

    return _redact(normalise_url(url))
