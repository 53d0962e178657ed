"""Writes that cannot be half-done (docs/reliability.md): run files are complete or absent, a
truncated or corrupt checkpoint is named and resume falls back to the one before it, a
truncated model is named on load, and a full disk ends a run with one line (exit 74), its
last complete checkpoint kept and loadable, no file that looks complete but is not."""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from agents.atomic import CorruptFileError, DiskFullError, atomic_path, check_zip, load_pickle
from agents.paths import PROJECT_ROOT as ROOT

TINY = {"eval_env_overrides": {"t_final": 1.0}, "eval.n_episodes": 1, "n_envs": 2,
        "hyperparams.n_steps": 64, "hyperparams.batch_size": 32, "hyperparams.n_epochs": 1,
        "hyperparams.policy_kwargs.net_arch": {"pi": [8], "vf": [8]},
        "eval.freq": 128, "checkpoint_freq": 128, "checkpoint_keep": 0}
ENV = {"t_final": 1.0, "predefined_time": 0.5}


def _train(out, timesteps, resume=False, **set_):
    from agents.learning.training import train

    return train("ppo", run_config=ROOT / "configs/dawson1994.yaml", timesteps=timesteps, out=out,
                 env_overrides=ENV, overrides={**TINY, **set_}, progress_bar=False, resume=resume)


def _cli_train(out, timesteps, **set_):
    from agents.cli import main

    args = ["train", "--algo", "ppo", "--run-config", str(ROOT / "configs/dawson1994.yaml"),
            "--timesteps", str(timesteps), "--out", str(out), "--no-progress-bar"]
    args += [a for k, v in ENV.items() for a in ("--env", f"{k}={v}")]
    args += [a for k, v in {**TINY, **set_}.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    return main(args)


def assert_no_half_files(run_dir: Path) -> None:
    """Every file left reads back: zips pass their CRCs, pickles unpickle, npz and JSON load;
    no temporary file is left."""
    for f in run_dir.rglob("*"):
        if not f.is_file() or "tb" in f.relative_to(run_dir).parts:
            continue
        assert ".tmp-" not in f.name, f"temporary file left: {f}"
        if f.suffix == ".zip":
            check_zip(f)
        elif f.suffix == ".pkl":
            load_pickle(f)
        elif f.suffix == ".npz":
            dict(np.load(f))
        elif f.suffix == ".json":
            json.loads(f.read_text())


# --- atomic writes ---------------------------------------------------------------------------------
def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("killed mid-write")
    assert target.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [target]
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new" and sorted(tmp_path.iterdir()) == [target]


def test_a_full_disk_is_named_and_the_old_file_stays(tmp_path):
    target = tmp_path / "vecnormalize.pkl"
    target.write_bytes(b"old")
    # torch reports a failed write inside a zip member as a RuntimeError with no errno
    for raised in (OSError(errno.ENOSPC, "No space left on device"),
                   RuntimeError("[enforce fail at inline_container.cc:778] . PytorchStreamWriter "
                                "failed writing file data/0: file write failed")):
        with pytest.raises(DiskFullError) as info, atomic_path(target) as tmp:
            tmp.write_bytes(b"part")
            raise raised
        assert str(target) in str(info.value) and info.value.exit_status == 74
        assert target.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [target]


# --- corrupt files ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished tiny run (256 env steps, a checkpoint every 128); tests copy it."""
    out = tmp_path_factory.mktemp("finished") / "run"
    _train(out, 256)
    return out


def test_resume_falls_back_past_a_truncated_checkpoint_and_names_it(finished_run, tmp_path, caplog):
    run = tmp_path / "run"
    shutil.copytree(finished_run, run)
    ck = run / "checkpoints"
    newest = ck / "rl_model_256_steps.zip"
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])  # cut short
    with caplog.at_level(logging.WARNING, logger="agents.learning.checkpoints"):
        summary = _train(run, 384, resume=True)
    assert summary["resumed_from_steps"] == 128 and summary["timesteps"] == 384
    assert str(newest) in caplog.text and "truncated or corrupt" in caplog.text
    assert_no_half_files(run)


def test_a_corrupt_pickle_is_skipped_and_named(finished_run, tmp_path, caplog):
    from agents.learning.checkpoints import latest_checkpoint

    run = tmp_path / "run"
    shutil.copytree(finished_run / "checkpoints", run / "checkpoints")
    vn = run / "checkpoints" / "rl_model_vecnormalize_256_steps.pkl"
    vn.write_bytes(vn.read_bytes()[:40])
    with caplog.at_level(logging.WARNING, logger="agents.learning.checkpoints"):
        assert latest_checkpoint(run).steps == 128
    assert str(vn) in caplog.text
    (run / "checkpoints" / "rl_model_vecnormalize_128_steps.pkl").unlink()  # a companion missing
    assert latest_checkpoint(run) is None


def test_a_truncated_model_or_statistics_file_is_named_on_load(finished_run, tmp_path, capsys):
    from agents.cli import main
    from agents.learning.loader import load_policy_dir

    for name in ("model.zip", "vecnormalize.pkl"):
        run = tmp_path / name
        shutil.copytree(finished_run, run)
        f = run / name
        f.write_bytes(f.read_bytes()[:100])
        with pytest.raises(CorruptFileError, match=str(f).replace(".", r"\.")):
            load_policy_dir(run)
    capsys.readouterr()
    assert main(["evaluate", "--policy", str(tmp_path / "model.zip"), "--episodes", "1",
                 "--out", str(tmp_path / "evaluation")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{tmp_path / 'model.zip' / 'model.zip'} is truncated" in err, err


# --- a full disk --------------------------------------------------------------------------------------
def test_a_full_disk_during_a_checkpoint_keeps_the_one_before(tmp_path, monkeypatch):
    """ENOSPC on the third model save (simulated: it works without root); the run stops with
    DiskFullError naming the file and the last complete checkpoint, which resume then uses."""
    from stable_baselines3.common.base_class import BaseAlgorithm

    real_save, calls = BaseAlgorithm.save, []

    def save(self, path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 3:
            Path(path).write_bytes(b"PK\x03\x04 part of a zip")
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real_save(self, path, *args, **kwargs)

    monkeypatch.setattr(BaseAlgorithm, "save", save)
    run = tmp_path / "run"
    with pytest.raises(DiskFullError) as info:
        _train(run, 640, **{"eval.freq": 10_000})  # no best_model saves: the 3rd save is a checkpoint
    message = str(info.value)
    assert "rl_model_384_steps.zip" in message and "last complete checkpoint" in message
    assert "rl_model_256_steps.zip" in message
    assert sorted(f.name for f in (run / "checkpoints").iterdir()) == [
        "rl_model_128_steps.zip", "rl_model_256_steps.zip",
        "rl_model_vecnormalize_128_steps.pkl", "rl_model_vecnormalize_256_steps.pkl"]
    assert not (run / "model.zip").exists() and not (run / "train_summary.json").exists()
    assert_no_half_files(run)
    monkeypatch.setattr(BaseAlgorithm, "save", real_save)
    summary = _train(run, 512, resume=True, **{"eval.freq": 10_000})
    assert summary["resumed_from_steps"] == 256 and summary["timesteps"] == 512


@contextlib.contextmanager
def _tmpfs(path: Path, size: str):
    path.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {res.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a size-limited tmpfs needs root")
def test_a_real_full_disk_ends_predef_train_with_one_line_and_exit_74(tmp_path, capsys):
    with _tmpfs(tmp_path / "small", "200k") as small:
        run = small / "run"
        assert _cli_train(run, 6400) == 74
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("predef train: error: disk full"), err
        assert_no_half_files(run)
        kept = sorted((run / "checkpoints").glob("rl_model_*_steps.zip"))
        assert kept and not (run / "train_summary.json").exists()
        subprocess.run(["mount", "-o", "remount,size=8m", str(small)], check=True)
        newest = max(int(f.name.split("_")[2]) for f in kept)
        summary = _train(run, newest + 128, resume=True)
        assert summary["resumed_from_steps"] == newest

