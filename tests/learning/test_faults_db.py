"""A database that goes away (docs/reliability.md), on a real PostgreSQL 15 server of this
module's own (stopped and started by the tests; password logins):

* two workers on a four-point grid ride out a ``pg_ctl restart`` and an outage in the middle of it:
  every point finishes once, no attempt fails, nothing is trained twice;
* past ``--db-outage-limit`` a worker stops with one line and exit status 75, its point
  resumable: the next worker resumes it from the checkpoint saved when it stopped;
* a wrong password is refused before anything is trained (one line, exit 2).

The outage lasts ``PREDEF_FAULTS_OUTAGE_S`` seconds (default 6, longer than the grid's
3-heartbeat staleness window, so that it tests the reaper's hold-off); the docs give the
figures measured by hand for 60 s.
"""

from __future__ import annotations

import csv
import math
import os
import re
import subprocess
import sys
import threading
import time

import pytest
import yaml

from agents.cli import main
from agents.learning.sweep import sweep, sweep_status
from agents.paths import PROJECT_ROOT as ROOT

pytestmark = pytest.mark.slow

PREDEF = [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main(sys.argv[1:]))"]
OUTAGE_S = float(os.environ.get("PREDEF_FAULTS_OUTAGE_S", "6"))
TINY = {"eval_env_overrides": {"t_final": 1.0}, "eval.n_episodes": 1, "n_envs": 2,
        "hyperparams.n_steps": 64, "hyperparams.batch_size": 32, "hyperparams.n_epochs": 1,
        "hyperparams.policy_kwargs.net_arch": {"pi": [8], "vf": [8]}}


def _grid(tmp_path, name, seeds, timesteps, checkpoint_freq):
    grid = {"study": name, "out": str(tmp_path / "out"), "heartbeat": 1,
            "env": {"t_final": 1.0, "predefined_time": 0.5},
            "set": {**TINY, "eval.freq": timesteps, "checkpoint_freq": checkpoint_freq},
            "blocks": [{"algo": "ppo", "task": "configs/dawson1994.yaml", "base": ["none"],
                        "timesteps": timesteps, "seed": list(seeds)}]}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(grid))
    return path


def _worker(path, url, *extra):
    return subprocess.Popen([*PREDEF, "sweep", "--grid", str(path), "--storage", url, *extra], cwd=ROOT,
                            env={**os.environ, "OMP_NUM_THREADS": "1"}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait(what, condition, procs, timeout=240):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return
        for p in procs:
            assert p.poll() is None, f"a worker ended before {what}: {p.communicate()}"
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


class _Watch:
    """(done, running) points of a study, read through one retrying storage (a fresh storage per
    poll would open a connection pool each time)."""

    def __init__(self, url, tmp_path, name):
        from agents.learning._storage import open_storage

        self.storage = open_storage(url, tmp_path / "unused.log", outage_limit=120)
        self.name, self.study = name, None

    def __call__(self):
        import optuna

        if self.study is None:
            try:
                self.study = optuna.load_study(study_name=self.name, storage=self.storage)
            except KeyError:  # not made yet
                return 0, 0
        states = [t.state for t in self.study.get_trials(deepcopy=False)]
        return states.count(optuna.trial.TrialState.COMPLETE), states.count(optuna.trial.TrialState.RUNNING)


def test_workers_ride_out_a_restart_and_an_outage(tmp_path, postgres_server):
    url = postgres_server.url()
    # four points: after the first finishes, two are still training for a point's length
    path = _grid(tmp_path, "outage", seeds=range(4), timesteps=512, checkpoint_freq=128)
    procs = [_worker(path, url, "--wait"), _worker(path, url, "--wait")]
    states = _Watch(url, tmp_path, "outage")
    try:
        _wait("two points training", lambda: states()[1] == 2, procs)
        t = time.time()
        postgres_server.restart()
        restart_s = time.time() - t
        _wait("a point finished and two training", lambda: states()[0] >= 1 and states()[1] == 2, procs)
        postgres_server.stop()
        time.sleep(OUTAGE_S)  # the workers train on meanwhile
        postgres_server.start()
        outs = [p.communicate(timeout=300) for p in procs]
    finally:
        for p in procs:
            p.kill()
    assert [p.returncode for p in procs] == [0, 0], outs
    logs = "".join(err for _, err in outs)
    assert "unreachable" in logs and "back after" in logs, logs
    st = sweep_status(path, storage=url)
    assert (st["done"], st["running"], st["left"], st["failed_attempts"]) == (4, 0, 0, 0), st
    with (tmp_path / "out" / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(r["point"] for r in rows) == [f"dawson1994/ppo_s{s}" for s in range(4)]
    assert all(r["resumed_from_steps"] == "" and int(r["timesteps"]) == 512 for r in rows), rows
    print(f"restart took {restart_s:.1f} s; outage {OUTAGE_S:g} s; outages seen by the workers: "
          + "; ".join(line for line in logs.splitlines() if "back after" in line))


def test_past_the_outage_limit_a_worker_stops_with_75_and_its_point_resumes(tmp_path, postgres_server):
    url = postgres_server.url()
    path = _grid(tmp_path, "limit", seeds=(0,), timesteps=2048, checkpoint_freq=128)
    run = tmp_path / "out" / "dawson1994" / "ppo_s0"
    proc = _worker(path, url, "--db-outage-limit", "1")
    lines: list[tuple[float, str]] = []  # (time, stderr line): when the worker said it stopped
    reader = threading.Thread(target=lambda: lines.extend((time.time(), ln) for ln in proc.stderr))
    reader.start()
    try:
        _wait("a checkpoint", lambda: any((run / "checkpoints").glob("rl_model_*_steps.zip")), [proc])
        postgres_server.stop()
        t = time.time()
        proc.wait(timeout=120)
        exited_s = time.time() - t
        reader.join(timeout=10)
    finally:
        proc.kill()
        postgres_server.start()
    err = "".join(ln for _, ln in lines)
    said_s = next((at - t for at, ln in lines if "predef sweep: error" in ln), math.nan)
    assert proc.returncode == 75, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("predef sweep: error: the study's database") and "--db-outage-limit 1" in last, err
    # stopped while training (train saved a checkpoint at that step), or, on a fast machine,
    # after training, when the result could not be told: either way nothing is redone. On a
    # loaded machine the outage can also reach a storage call made from training itself before
    # the heartbeat's interrupt: then the point resumes from its newest periodic checkpoint
    # (at most one checkpoint interval redone)
    interrupted = re.search(r"interrupted at (\d+) env steps", err)
    summary_file = run / "train_summary.json"
    finished = summary_file.stat().st_mtime if not interrupted and summary_file.is_file() else None
    newest = max((int(re.search(r"rl_model_(\d+)_steps", c.name).group(1))
                  for c in (run / "checkpoints").glob("rl_model_*_steps.zip")), default=None)
    status = sweep(path, storage=url)  # the next worker: the point is re-queued (its worker is gone)
    assert (status["done"], status["left"], status["failed_attempts"]) == (1, 0, 1)
    with (tmp_path / "out" / "results.csv").open() as fh:
        (row,) = list(csv.DictReader(fh))
    # a PPO run resumed mid-rollout ends with its last full rollout (2 envs x 64 steps)
    assert 2048 <= int(row["timesteps"]) < 2048 + 128, row
    if interrupted:
        assert int(row["resumed_from_steps"]) == int(interrupted.group(1)), (row, err)
    elif finished is not None:
        assert row["resumed_from_steps"] == "" and summary_file.stat().st_mtime == finished
    else:
        assert newest is not None and int(row["resumed_from_steps"]) == newest, (row, err)
    print(f"worker's error line {said_s:.1f} s and its exit {exited_s:.1f} s after the server stopped; "
          + (f"resumed from {interrupted.group(1)} env steps, the step it stopped at" if interrupted
             else "its finished run was taken as it was" if finished is not None
             else f"resumed from its newest checkpoint ({newest} env steps)"))


def test_a_wrong_password_is_refused_before_training(tmp_path, postgres_server, capsys):
    path = _grid(tmp_path, "password", seeds=(0,), timesteps=128, checkpoint_freq=128)
    assert main(["sweep", "--grid", str(path), "--storage", postgres_server.url("wrong")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "refused the user name or password" in err, err
    assert "wrong" not in err  # the password is not echoed
    assert not (tmp_path / "out").exists()
