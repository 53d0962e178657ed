"""``predef sweep``: bad grids (exit 2, nothing written), a grid on the local journal file (each
point once, re-runs add nothing), the resume of a worker killed with SIGKILL mid-training (from
its checkpoint, the point completes once), and two workers on one PostgreSQL study."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from agents.cli import main
from agents.learning.sweep import load_grid, sweep, sweep_status
from agents.paths import PROJECT_ROOT as ROOT

PREDEF = [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main(sys.argv[1:]))"]
TINY_SET = {"eval_env_overrides": {"t_final": 1.0}, "eval.n_episodes": 1, "n_envs": 2,
            "hyperparams.n_steps": 64, "hyperparams.batch_size": 32, "hyperparams.n_epochs": 1,
            "hyperparams.policy_kwargs.net_arch": {"pi": [8], "vf": [8]}}


def _grid(tmp_path, seeds=(0, 1), timesteps=128, name="g", **set_):
    grid = {"study": name, "out": str(tmp_path / "out"), "heartbeat": 2,
            "env": {"t_final": 1.0, "predefined_time": 0.5},
            "set": {**TINY_SET, "eval.freq": timesteps, "checkpoint_freq": timesteps, **set_},
            "blocks": [{"algo": "ppo", "task": "configs/dawson1994.yaml", "base": ["none"],
                        "timesteps": timesteps, "seed": list(seeds)}]}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(grid))
    return path


def _rows(tmp_path):
    with (tmp_path / "out" / "results.csv").open() as fh:
        return list(csv.DictReader(fh))


def test_shipped_grids_load():
    assert len(load_grid(ROOT / "studies/rl_leaderboard/grids/shipped_configs.yaml").points) == 55
    assert len(load_grid(ROOT / "configs/sweeps/tiny.yaml").points) == 5
    assert len(load_grid(ROOT / "studies/rl_baselines/grid.yaml").points) == 63


def test_order_seed_runs_every_configuration_before_the_next_seed(tmp_path):
    path = _grid(tmp_path, seeds=(0, 1, 2))
    data = yaml.safe_load(path.read_text())
    data["blocks"].append({**data["blocks"][0], "group": "other"})
    path.write_text(yaml.safe_dump(data))
    grid_order = [(p.group, p.seed) for p in load_grid(path).points]
    assert grid_order == [(g, s) for g in ("dawson1994", "other") for s in (0, 1, 2)]
    data["order"] = "seed"
    path.write_text(yaml.safe_dump(data))
    assert [(p.group, p.seed) for p in load_grid(path).points] == \
        [(g, s) for s in (0, 1, 2) for g in ("dawson1994", "other")]


@pytest.mark.parametrize("change, message", [
    ({"bogus": 1}, "unknown key"),
    ({"blocks": [{"algo": "ppo", "task": "configs/dawson1994.yaml", "timesteps": 10, "seed": 0, "sede": 1}]},
     "sede"),
    ({"set": {"hyperparams.not_an_arg": 1}}, "unknown hyperparameter(s) ['not_an_arg']"),
    ({"blocks": [{"algo": "ppo", "task": "configs/dawson1994.yaml", "timesteps": 0, "seed": 0}]},
     "timesteps must be positive"),
    ({"order": "random"}, "order must be one of ['grid', 'seed']"),
    ({"blocks": [{"algo": "a2c", "task": "configs/dawson1994.yaml", "timesteps": 10, "seed": 0}]},
     "algo must be one of"),
])
def test_bad_grid_exits_2_and_writes_nothing(tmp_path, capsys, change, message):
    path = _grid(tmp_path)
    data = yaml.safe_load(path.read_text())
    data.update(change)
    path.write_text(yaml.safe_dump(data))
    assert main(["sweep", "--grid", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("predef sweep: error: ") and message in err, err
    assert not (tmp_path / "out").exists()


def test_unreachable_storage_exits_2(tmp_path, capsys):
    assert main(["sweep", "--grid", str(_grid(tmp_path)), "--storage", "postgresql://x@127.0.0.1:1/db"]) == 2
    assert "unreachable" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_sweep_on_local_file_runs_each_point_once(tmp_path, capsys):
    path = _grid(tmp_path)
    assert main(["sweep", "--grid", str(path)]) == 0
    rows = _rows(tmp_path)
    assert [r["point"] for r in rows] == ["dawson1994/ppo_s0", "dawson1994/ppo_s1"]
    for r in rows:
        assert int(r["timesteps"]) == 128 and (tmp_path / "out" / r["point"] / "model.zip").is_file()
        assert (tmp_path / "out" / r["point"] / "sweep_point.json").is_file()
    assert main(["sweep", "--grid", str(path)]) == 0  # nothing left: no new trials
    st = sweep_status(path)
    assert (st["done"], st["running"], st["left"], st["failed_attempts"]) == (2, 0, 0, 0)
    assert len(_rows(tmp_path)) == 2
    capsys.readouterr()
    assert main(["sweep", "--grid", str(path), "--status"]) == 0
    assert "2 done, 0 running, 0 left of 2" in capsys.readouterr().out
    changed = _grid(tmp_path, seeds=(0, 1, 2))  # same study name, another grid
    assert main(["sweep", "--grid", str(changed)]) == 2


def test_killed_worker_resumes_from_its_checkpoint(tmp_path):
    """SIGKILL a worker after its first checkpoint; the next worker re-queues the point (dead pid),
    resumes from the checkpoint and completes it once."""
    path = _grid(tmp_path, seeds=(0,), timesteps=6400, name="kill", **{"checkpoint_freq": 128,
                                                                       "eval.freq": 640})
    ckpts = tmp_path / "out" / "dawson1994" / "ppo_s0" / "checkpoints"
    proc = subprocess.Popen([*PREDEF, "sweep", "--grid", str(path)], cwd=ROOT,
                            env={**os.environ, "OMP_NUM_THREADS": "1"},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list(ckpts.glob("rl_model_*_steps.zip")):
        assert proc.poll() is None, "worker finished before a checkpoint was seen"
        time.sleep(0.05)
    time.sleep(0.3)
    assert proc.poll() is None, "worker finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    st = sweep_status(path)
    assert st["running"] == 1 and st["done"] == 0
    status = sweep(path)
    assert (status["done"], status["left"], status["running"]) == (1, 0, 0)
    rows = _rows(tmp_path)
    assert len(rows) == 1 and int(rows[0]["timesteps"]) == 6400
    assert 0 < int(rows[0]["resumed_from_steps"]) < 6400
    assert status["failed_attempts"] == 1  # the killed attempt, re-queued once


def test_two_workers_on_postgres_run_each_point_once(tmp_path, postgres_url):
    import optuna

    path = _grid(tmp_path, seeds=(0, 1, 2, 3), name="pg")
    procs = [subprocess.Popen([*PREDEF, "sweep", "--grid", str(path), "--storage", postgres_url],
                              cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"},
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for _ in range(2)]
    logs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], logs
    trials = optuna.load_study(study_name="pg", storage=postgres_url).get_trials()
    complete = [t.params["point"] for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert sorted(complete) == [f"dawson1994/ppo_s{s}" for s in range(4)]
    assert len(_rows(tmp_path)) == 4
    st = sweep_status(path, storage=postgres_url)
    assert (st["done"], st["left"]) == (4, 0)


def test_latest_checkpoint_skips_one_a_killed_writer_left_incomplete(tmp_path):
    import pickle
    import zipfile

    from agents.learning.checkpoints import latest_checkpoint

    ck = tmp_path / "checkpoints"
    ck.mkdir()
    for steps in (100, 200, 300):
        with zipfile.ZipFile(ck / f"rl_model_{steps}_steps.zip", "w") as zf:
            zf.writestr("data", "{}")
        if steps != 300:  # 300: killed before its VecNormalize was written
            (ck / f"rl_model_vecnormalize_{steps}_steps.pkl").write_bytes(pickle.dumps({}))
    (ck / "rl_model_200_steps.zip").write_bytes((ck / "rl_model_200_steps.zip").read_bytes()[:10])
    found = latest_checkpoint(tmp_path)
    assert found.steps == 100 and found.vecnormalize.name == "rl_model_vecnormalize_100_steps.pkl"
    assert latest_checkpoint(tmp_path / "none") is None


def test_a_requeued_point_runs_in_its_grid_place(tmp_path):
    from optuna.trial import TrialState

    from agents.learning._queue import claim
    from agents.learning.sweep import _open, queue_rank

    grid = load_grid(_grid(tmp_path, seeds=(0, 1, 2)))
    study, _, retry = _open(grid, None, create=True)
    first = claim(study, queue_rank(grid))
    frozen = study._storage.get_trial(first._trial_id)
    assert frozen.params["point"] == grid.points[0].key
    study.tell(first, state=TrialState.FAIL)
    retry(study, study._storage.get_trial(first._trial_id))  # re-queued: a new, last trial
    assert claim(study, queue_rank(grid)).params["point"] == grid.points[0].key
    assert claim(study).params["point"] == grid.points[1].key  # trial-number order
