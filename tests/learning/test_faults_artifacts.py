"""Artifacts that travel (docs/reliability.md): two workers that share nothing but the
PostgreSQL study and the artifact folder (each its own ``--out``). The first is killed with
SIGKILL mid-point; the second resumes that point from the checkpoint the first uploaded (no
more than one checkpoint interval redone), the results table has the point once, and
``--fetch`` brings the finished run to a third folder. Bad input is refused before training:
an artifact folder that cannot be written, a study whose grid changed under it."""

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
from agents.learning.sweep import fetch, sweep
from agents.paths import PROJECT_ROOT as ROOT

PREDEF = [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main(sys.argv[1:]))"]
TINY = {"eval_env_overrides": {"t_final": 1.0}, "eval.n_episodes": 1, "n_envs": 2,
        "hyperparams.n_steps": 64, "hyperparams.batch_size": 32, "hyperparams.n_epochs": 1,
        "hyperparams.policy_kwargs.net_arch": {"pi": [8], "vf": [8]}}
FREQ = 128  # checkpoint interval, env steps


def _grid(tmp_path, name, seeds=(0,), timesteps=1024):
    grid = {"study": name, "out": "unused", "heartbeat": 1,
            "env": {"t_final": 1.0, "predefined_time": 0.5},
            "set": {**TINY, "eval.freq": 512, "checkpoint_freq": FREQ},
            "blocks": [{"algo": "ppo", "task": "configs/dawson1994.yaml", "base": ["none"],
                        "timesteps": timesteps, "seed": list(seeds)}]}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(grid))
    return path


def _uploaded_steps(storage, name):
    """Env steps of the newest checkpoint the study points at (-1: none yet)."""
    import optuna

    try:
        study = optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        return -1
    return max([t.user_attrs.get("checkpoint", {}).get("steps", -1) for t in study.get_trials()] + [-1])


@pytest.mark.slow
def test_a_lost_workers_point_resumes_elsewhere_from_its_uploaded_checkpoint(tmp_path, postgres_url, capsys):
    from agents.learning.loader import load_policy_dir

    path, art = _grid(tmp_path, "lost"), tmp_path / "artifacts"
    out_a, out_b = tmp_path / "machine_a", tmp_path / "machine_b"
    a = subprocess.Popen([*PREDEF, "sweep", "--grid", str(path), "--storage", postgres_url,
                          "--out", str(out_a), "--artifacts", str(art)], cwd=ROOT,
                         env={**os.environ, "OMP_NUM_THREADS": "1"},
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    import optuna

    storage = optuna.storages.RDBStorage(postgres_url)
    try:
        deadline = time.time() + 240
        while (seen := _uploaded_steps(storage, "lost")) < FREQ:  # an upload, not a sleep
            assert a.poll() is None, f"worker A ended before an upload: {a.communicate()}"
            assert time.time() < deadline, "no checkpoint was uploaded"
            time.sleep(0.1)
        os.kill(a.pid, signal.SIGKILL)  # machine A is lost, with its run directory
        a.wait()
    finally:
        a.kill()
    local = [int(f.name.split("_")[2])
             for f in (out_a / "dawson1994/ppo_s0/checkpoints").glob("rl_model_*_steps.zip")]
    status = sweep(path, storage=postgres_url, out=out_b, artifacts=art)
    assert (status["done"], status["left"], status["failed_attempts"]) == (1, 0, 1)
    with (out_b / "results.csv").open() as fh:
        (row,) = list(csv.DictReader(fh))
    resumed = int(row["resumed_from_steps"])
    assert row["point"] == "dawson1994/ppo_s0" and int(row["timesteps"]) == 1024
    assert resumed >= seen and max(local) - resumed <= FREQ, (seen, local, resumed)
    with capsys.disabled():  # the measurement, for docs/reliability.md (pytest -s)
        print(f"A had checkpoints up to {max(local)} env steps when killed (an upload at {seen} "
              f"seen); B resumed from {resumed}")

    dest = tmp_path / "fetched"  # a third place gets the finished run from the store
    got = fetch(path, dest, art, storage=postgres_url)
    assert got["fetched"] == ["dawson1994/ppo_s0"] and got["not_uploaded"] == []
    for name in ("model.zip", "vecnormalize.pkl", "best_model.zip", "evaluations.npz",
                 "train_summary.json", "resolved_config.yaml", "sweep_point.json"):
        assert (dest / "dawson1994/ppo_s0" / name).is_file(), name
    load_policy_dir(dest / "dawson1994/ppo_s0")
    with (dest / "results.csv").open() as fh:
        assert [r["point"] for r in csv.DictReader(fh)] == ["dawson1994/ppo_s0"]

    changed = _grid(tmp_path, "lost", seeds=(0, 1))  # the same study, another grid
    capsys.readouterr()
    assert main(["sweep", "--grid", str(changed), "--storage", postgres_url, "--out",
                 str(tmp_path / "machine_c"), "--artifacts", str(art)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "was made for something else (grid:" in err, err
    assert not (tmp_path / "machine_c" / "dawson1994").exists()


def _read_only_folder(tmp_path):
    """A folder this process cannot write: mode 555, or for root (who ignores modes) a
    read-only tmpfs; where root cannot mount, a file standing where the folder should be."""
    folder = tmp_path / "read_only"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        return folder, None
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        folder.rmdir()
        folder.write_text("a file, not a folder")
        return folder, None
    return folder, ["umount", "-l", str(folder)]


def test_an_artifact_folder_that_cannot_be_written_is_refused_before_training(tmp_path, capsys):
    path = _grid(tmp_path, "readonly")
    folder, undo = _read_only_folder(tmp_path)
    try:
        for spec in (folder, folder / "sub"):
            assert main(["sweep", "--grid", str(path), "--out", str(tmp_path / "out"),
                         "--artifacts", str(spec)]) == 2
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1 and "is not a writable folder" in err, err
            assert not (tmp_path / "out").exists()
    finally:
        if undo:
            subprocess.run(undo, capture_output=True)
    assert main(["sweep", "--grid", str(path), "--fetch", str(tmp_path / "dest")]) == 2
    assert "--fetch needs --artifacts" in capsys.readouterr().err
