"""``predef tune``: bad input (exit 2, nothing written), a study on the local journal file, and two
worker processes sharing one study on a real PostgreSQL server (``postgres_url`` fixture)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from agents.cli import main
from agents.learning._storage import open_storage, open_study
from agents.learning.config import load_train_config
from agents.learning.tune import tune
from agents.paths import PROJECT_ROOT as ROOT

PREDEF = [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main(sys.argv[1:]))"]

# 128 env steps of 1 s episodes, 8x8 networks, one evaluation: a trial takes about a second.
TINY = ["--set", "n_envs=2", "--set", "hyperparams.n_steps=64", "--set", "hyperparams.batch_size=32",
        "--set", "hyperparams.n_epochs=2", "--set", "hyperparams.policy_kwargs.net_arch={pi: [8], vf: [8]}",
        "--set", "env_overrides={t_final: 1.0, predefined_time: 0.5}",
        "--set", "eval_env_overrides={t_final: 1.0}", "--set", "eval.n_episodes=1",
        "--timesteps", "128", "--n-evaluations", "1"]


def _rc(argv) -> int:
    """main's exit status, whether the error comes from argparse (SystemExit) or ConfigError."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _tune_args(out, *extra, study="s", algo="ppo"):
    return ["tune", "--algo", algo, "--study", study, "--out", str(out),
            "--config-out", str(out / "tuned.yaml"), *TINY, *extra]


@pytest.mark.parametrize("extra, message", [
    (["--trials", "0"], "--trials"),
    (["--trials", "1", "--timesteps", "0"], "--timesteps"),
    (["--trials", "1", "--set", "hyperparams.not_a_ppo_arg=1"],
     "unknown hyperparameter(s) ['not_a_ppo_arg']"),
    (["--trials", "1", "--storage", "postgresql://nobody@127.0.0.1:1/none"], "is unreachable"),
    (["--trials", "1", "--storage", "nosuchdialect://x"], "--storage"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, extra, message):
    out = tmp_path / "tune"
    assert _rc(_tune_args(out, *extra)) == 2
    err = capsys.readouterr().err
    assert err.startswith("predef tune: error: ") and message in err
    assert not out.exists()


def test_study_made_for_another_algorithm_is_refused(tmp_path, capsys):
    out = tmp_path / "tune"
    out.mkdir()
    storage = open_storage(None, out / "study.log")
    open_study(storage, "s", {"command": "tune", "algo": "sac", "residual": False, "env": None,
                              "timesteps": 128, "config": "configs/train/sac.yaml", "controller": None})
    before = sorted(p.name for p in out.iterdir())
    assert main(_tune_args(out, "--trials", "1")) == 2
    err = capsys.readouterr().err
    assert "made for something else" in err and "algo: study has 'sac', asked 'ppo'" in err
    assert sorted(p.name for p in out.iterdir()) == before


def test_unknown_env_id_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(_tune_args(tmp_path / "t", "--trials", "1", "--env", "predef_env/Nope-v0"))
    assert exc.value.code == 2


def test_tune_on_local_file_writes_study_trials_and_tuned_config(tmp_path):
    import optuna

    out = tmp_path / "tune"
    assert main(_tune_args(out, "--trials", "2")) == 0
    study = optuna.load_study(study_name="s", storage=open_storage(None, out / "study.log"))
    states = [t.state for t in study.trials]
    assert len(states) == 2 and all(s.is_finished() for s in states)
    assert study.user_attrs["predef"]["algo"] == "ppo"
    assert {p.name for p in (out / "trials").iterdir()} == {"0", "1"}
    cfg = load_train_config("ppo", out / "tuned.yaml")  # a valid train config
    best = study.best_trial
    assert cfg.hyperparams["learning_rate"] == pytest.approx(best.params["learning_rate"])
    assert cfg.hyperparams["n_steps"] == 64  # fixed by --set, not tuned
    # a second run of the same command joins the study
    assert main(_tune_args(out, "--trials", "1")) == 0
    assert len(optuna.load_study(study_name="s", storage=open_storage(None, out / "study.log")).trials) == 3


def test_two_workers_share_a_postgres_study(tmp_path, postgres_url):
    """Two processes, 2 trials each, one study: 4 trials, numbers 0..3, both workers recorded."""
    import optuna

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    procs = [subprocess.Popen([*PREDEF,
                               *_tune_args(tmp_path / f"w{k}", "--trials", "2", "--storage", postgres_url,
                                           study="shared")],
                              cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for k in range(2)]
    logs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], logs
    study = optuna.load_study(study_name="shared", storage=postgres_url)
    trials = study.get_trials()
    assert sorted(t.number for t in trials) == [0, 1, 2, 3]
    assert all(t.state.is_finished() for t in trials)
    workers = {t.user_attrs["worker"] for t in trials}
    assert len(workers) == 2 and all(sum(t.user_attrs["worker"] == w for t in trials) == 2 for w in workers)


@pytest.mark.parametrize("trials, timesteps, message", [(0, 10, "--trials"), (1, -5, "--timesteps")])
def test_library_tune_refuses_non_positive_counts(tmp_path, trials, timesteps, message):
    from predef_env.config import ConfigError

    with pytest.raises(ConfigError, match=f"{message} must be a positive integer"):
        tune("ppo", trials, timesteps, "s", tmp_path / "t")
    assert not (tmp_path / "t").exists()


def test_check_hyperparams_is_the_model_check_for_both_agents():
    from agents.learning.tune import check_hyperparams
    from predef_env.config import ConfigError

    cfg = load_train_config("ppo")
    check_hyperparams("ppo", cfg, {"hyperparams.gamma": 0.99})
    with pytest.raises(ConfigError, match=r"hyperparams\.gamma must lie in \(0, 1\]"):
        check_hyperparams("ppo", cfg, {"hyperparams.gamma": 1.5})  # a range, not only a name
    with pytest.raises(ConfigError, match=r"unknown hyperparameter\(s\) \['not_an_arg'\]"):
        check_hyperparams("ppo", cfg, {"residual.hyperparams.not_an_arg": 1})


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
@pytest.mark.parametrize("residual", [False, True])
def test_search_spaces_tune_the_action_scale_and_load_as_train_configs(algo, residual):
    """Every walk through a space is a config that loads: the action scale is tuned (the whole
    supply, None, is one choice from scratch), off-policy gradient steps are a multiple of
    train_freq, and a PPO rollout of the shipped 64 envs is 1024-8192 samples."""
    import optuna

    from agents.learning.search_spaces import SEARCH_SPACES

    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3))
    for _ in range(12):
        trial = study.ask()
        over = SEARCH_SPACES[algo](trial, residual)
        scale_key = "residual.scale" if residual else "scratch.u_limit"
        assert scale_key in over
        cfg = load_train_config(algo, None, over)
        agent = cfg.agent(residual)
        assert getattr(agent, scale_key.split(".")[1]) == over[scale_key]
        if algo == "ppo":
            hp = cfg.hyperparams
            assert 1024 <= cfg.n_envs * hp["n_steps"] <= 8192  # samples per rollout
        else:
            hp = {**cfg.hyperparams, **agent.hyperparams}
            assert hp["gradient_steps"] % hp["train_freq"] == 0
        study.tell(trial, 0.0)


def _snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts}


def test_tune_writes_nothing_outside_out_by_default(tmp_path):
    """Without --config-out the tuned config goes inside --out; the shipped configs (the
    installed package's data) are byte-for-byte what they were."""
    from agents.paths import CONFIG_DIR

    before = _snapshot(CONFIG_DIR)
    out = tmp_path / "tune"
    argv = ["tune", "--algo", "ppo", "--study", "s", "--out", str(out), *TINY, "--trials", "1"]
    assert main(argv) == 0
    assert _snapshot(CONFIG_DIR) == before
    assert (out / "ppo_default.yaml").is_file()
    load_train_config("ppo", out / "ppo_default.yaml")  # a valid train config
