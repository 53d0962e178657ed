"""Bad input never gives a traceback or creates outputs; run directories are atomic; JSON is strict.

The table drives ``predef`` in-process (``main(argv)``): every bad invocation exits 2 with one
``predef CMD: error: ...`` line on stderr, no traceback, and no output directory. A few cases
run as real subprocesses. Then: every JSON file the commands write parses with a parser that
rejects bare Infinity/NaN; an existing run directory is refused before computing; an
interrupted run leaves nothing behind; configs resolve by name from another directory.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.cli import main
from agents.outputs import dumps_json, read_json, run_directory
from agents.paths import PROJECT_ROOT as ROOT
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError, load_yaml


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    """Small run config, malformed/empty YAMLs, an existing file and a non-empty folder."""
    texts = {
        "run.yaml": ("env:\n  plant: dawson1994\n  t_final: 0.3\n  predefined_time: 0.2\n"
                     f"controller: {ROOT / 'configs' / 'controller' / 'paper.yaml'}\n"
                     "x0: [0.1, 0.1, 0.1]\n"),
        "bad.yaml": "env:\n  plant: [paper\n  dt: 0.01\n",
        "empty.yaml": "",
        "t_beyond.yaml": "env:\n  t_final: 10.0\n  predefined_time: 20.0\n",
        "far.yaml": "env:\n  x0_range: 1.0e9\n",
        "strbool.yaml": "env:\n  normalize_obs: 'false'\n",
        "booldt.yaml": "env:\n  dt: true\n",
        "afile.txt": "x",
    }
    paths = {}
    for name, text in texts.items():
        paths[name.split(".")[0]] = tmp_path / name
        paths[name.split(".")[0]].write_text(text)
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("finished work")
    return {**paths, "full": full}


# (argv with {run}, {bad}, ... and {out} placeholders, text the error line must contain)
BAD = [
    # malformed / empty / invalid configs
    (["simulate", "--config", "{bad}", "--out", "{out}"], "line 3"),
    (["simulate", "--config", "{empty}", "--out", "{out}"], "empty config"),
    (["simulate", "--config", "nope", "--out", "{out}"], "not found"),
    (["simulate", "--config", "{t_beyond}", "--out", "{out}"], "predefined_time"),
    (["simulate", "--config", "{far}", "--out", "{out}"], "x0_range"),
    (["simulate", "--config", "{strbool}", "--out", "{out}"], "normalize_obs"),
    (["simulate", "--config", "{booldt}", "--out", "{out}"], "dt"),
    (["evaluate", "--config", "{bad}", "--out", "{out}"], "malformed YAML"),
    (["train", "--algo", "ppo", "--config", "{bad}", "--out", "{out}"], "malformed YAML"),
    (["train", "--algo", "ppo", "--run-config", "{empty}", "--out", "{out}"], "empty config"),
    # --out
    (["simulate", "--config", "{run}", "--out", "{afile}"], "existing file"),
    (["simulate", "--config", "{run}", "--out", "{full}"], "--overwrite"),
    (["evaluate", "--config", "{run}", "--out", "{full}"], "--overwrite"),
    (["montecarlo", "--config", "{run}", "--out", "{full}"], "--overwrite"),
    (["compare", "--config", "{run}", "--policies", "analytic", "--out", "{full}"], "--overwrite"),
    (["train", "--algo", "ppo", "--out", "{full}", "--timesteps", "10"], "--overwrite"),
    # wrong type and range of each numeric flag
    (["simulate", "--config", "{run}", "--out", "{out}", "--dpi", "0"], "--dpi"),
    (["simulate", "--config", "{run}", "--out", "{out}", "--dpi", "x"], "--dpi"),
    (["simulate", "--config", "{run}", "--out", "{out}", "--dt", "-1"], "--dt"),
    (["simulate", "--config", "{run}", "--out", "{out}", "--dt", "nan"], "--dt"),
    (["simulate", "--config", "{run}", "--out", "{out}", "--t-final", "0"], "--t-final"),
    (["simulate", "--config", "{run}", "--out", "{out}", "--t-final", "inf"], "--t-final"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--seed", "-1"], "--seed"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--seed", "1.5"], "--seed"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--seed", str(2**32)], "--seed"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--episodes", "0"], "--episodes"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--episodes", "two"], "--episodes"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--policy", "nope"], "not found"),
    (["montecarlo", "--config", "{run}", "--out", "{out}", "--band", "-0.1"], "--band"),
    (["montecarlo", "--config", "{run}", "--out", "{out}", "--n", "0"], "--n"),
    (["montecarlo", "--config", "{run}", "--out", "{out}", "--x0-file", "missing.npy"], "--x0-file"),
    (["montecarlo", "--config", "{run}", "--out", "{out}", "--norm-range", "0", "1"], "norm_range"),
    (["montecarlo", "--config", "{run}", "--out", "{out}", "--eta-range", "2", "1"], "eta_range"),
    (["compare", "--config", "{run}", "--out", "{out}", "--policies", "a=analytic", "a=zero"],
     "unique"),
    (["compare", "--config", "{run}", "--out", "{out}", "--policies", "analytic",
      "--episodes", "-3"], "--episodes"),
    (["train", "--algo", "ppo", "--out", "{out}", "--timesteps", "0"], "--timesteps"),
    (["train", "--algo", "ppo", "--out", "{out}", "--timesteps", "-10"], "--timesteps"),
    (["train", "--algo", "ppo", "--out", "{out}", "--timesteps", "10",
      "--set", "hyperparams.learning_rat=1e-3"], "learning_rat"),
    (["train", "--algo", "ppo", "--out", "{out}", "--timesteps", "10",
      "--set", "hyperparams.learning_rate=-1"], "learning_rate"),
    (["train", "--algo", "ppo", "--out", "{out}", "--timesteps", "10",
      "--set", "hyperparams.gamma=2"], "gamma"),
    (["train", "--algo", "nope", "--out", "{out}"], "--algo"),
    (["train", "--algo", "ppo", "--out", "{out}", "--controller", "nope.yaml"], "not found"),
    (["sweep-tj", "--config", "{run}", "--tj", "1", "--n", "0", "--out", "{out}"], "--n"),
    (["sweep-tj", "--config", "{run}", "--tj", "1", "--out", "{full}"], "--overwrite"),
    # missing required flags and unknown flags (argparse's own errors)
    (["simulate", "--out", "{out}"], "--config"),
    (["evaluate", "--config", "{run}"], "--out"),
    (["simulate", "--config", "{run}", "--out", "{out}", "--bogus"], "--bogus"),
]


def _fill(argv: list[str], files: dict[str, Path], out: Path) -> list[str]:
    subs = {f"{{{k}}}": str(v) for k, v in files.items()} | {"{out}": str(out)}
    return [subs.get(a, a) for a in argv]


def _run_in_process(argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse exits itself on a bad value
        rc = exc.code
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("argv, needle", BAD, ids=[" ".join(a[:1] + a[-2:]) for a, _ in BAD])
def test_bad_invocation_exits_2_with_one_line_and_no_output(argv, needle, files, tmp_path,
                                                            capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    before = sorted(p.name for p in tmp_path.iterdir())
    rc, err = _run_in_process(_fill(argv, files, out), capsys)
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"predef {argv[0]}: error: "), err
    assert needle in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no partial folder either
    assert (files["full"] / "keep.txt").read_text() == "finished work"


@pytest.mark.parametrize("argv, needle", [
    (["simulate", "--config", "{bad}", "--out", "{out}"], "malformed YAML"),
    (["evaluate", "--config", "{run}", "--out", "{out}", "--seed", "-1"], "--seed"),
])
def test_bad_invocation_subprocess(argv, needle, files, tmp_path) -> None:
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "agents.cli", *_fill(argv, files, out)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and needle in res.stderr
    assert "Traceback" not in res.stderr and not out.exists()


# ---------------------------------------------------------------------------- strict JSON


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_every_json_file_the_commands_write_is_strict(files, tmp_path, capsys) -> None:
    run = str(files["run"])
    outs = {
        "simulate": ["simulate", "--config", run, "--no-figures"],
        "evaluate": ["evaluate", "--config", run, "--episodes", "2"],
        "montecarlo": ["montecarlo", "--config", run, "--n", "4", "--no-plots", "--band", "1e-6"],
        "compare": ["compare", "--config", run, "--policies", "analytic", "zero", "--episodes", "2"],
        "sweep-tj": ["sweep-tj", "--config", run, "--tj", "0.1", "0.2", "--n", "2", "--no-plots"],
        "train": ["train", "--algo", "ppo", "--timesteps", "64", "--run-config", run,
                  "--set", "n_envs=1", "--set", "hyperparams.n_steps=32",
                  "--set", "hyperparams.batch_size=32", "--set", "eval.freq=64",
                  "--set", "eval.n_episodes=1", "--set", "env_overrides.t_final=0.3"],
    }
    found = 0
    for name, argv in outs.items():
        out = tmp_path / name
        assert main([*argv, "--out", str(out), "--quiet"]) == 0, name
        printed = capsys.readouterr().out
        if printed.lstrip().startswith("{"):
            _strict(printed[:printed.rindex("}") + 1])
        for f in out.rglob("*.json"):
            _strict(f.read_text())
            found += 1
        assert not list(tmp_path.glob(f".{name}.partial-*"))
    assert found >= 8
    # never settles in a 1e-6 band: inf is written as the string "Infinity" and read back
    s = read_json(tmp_path / "montecarlo" / "summary.json")
    assert s["settling_times"] == [np.inf] * 4
    assert "Infinity" not in dumps_json({"x": float("inf")}).replace('"Infinity"', "")


def test_info_prints_strict_json(capsys) -> None:
    assert main(["info", "--no-quantizer"]) == 0
    _strict(capsys.readouterr().out)


# ---------------------------------------------------------------------------- run directories


def test_overwrite_replaces_only_when_complete_and_empty_dir_is_fine(files, tmp_path) -> None:
    empty = tmp_path / "empty_dir"
    empty.mkdir()
    assert main(["simulate", "--config", str(files["run"]), "--out", str(empty), "--quiet",
                 "--no-figures"]) == 0
    assert (empty / "metrics.json").is_file()
    full = files["full"]
    assert main(["simulate", "--config", str(files["run"]), "--out", str(full), "--quiet",
                 "--no-figures", "--overwrite"]) == 0
    assert (full / "metrics.json").is_file() and not (full / "keep.txt").exists()
    assert [p.name for p in tmp_path.iterdir() if ".partial-" in p.name or ".replaced-" in p.name] == []


def test_interrupted_run_leaves_nothing(tmp_path) -> None:
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        with run_directory(out) as tmp:
            (tmp / "metrics.json").write_text("{}")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "a.txt").write_text("kept")
    with pytest.raises(RuntimeError):
        with run_directory(tmp_path / "old", overwrite=True) as tmp:
            raise RuntimeError("failed half way")
    assert (tmp_path / "old" / "a.txt").read_text() == "kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old"]


def test_ctrl_c_in_a_command_exits_130_without_output(files, tmp_path, monkeypatch, capsys) -> None:
    import agents.experiments.simulation as simulation

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "run", interrupted)
    out = tmp_path / "out"
    assert main(["simulate", "--config", str(files["run"]), "--out", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob(".out.partial-*"))


# ---------------------------------------------------------------------------- strict env types


@pytest.mark.parametrize("kwargs, needle", [
    ({"dt": True}, "dt"), ({"t_final": False}, "t_final"), ({"normalize_obs": "false"}, "normalize_obs"),
    ({"normalize_obs": 0}, "normalize_obs"), ({"predefined_time": 50.0}, "predefined_time"),
    ({"x0_range": 1e9}, "x0_range"), ({"x0": [1e9, 0, 0]}, "x0"),
    ({"dead_time_steps": True}, "dead_time_steps"),
])
def test_env_rejects_loose_types(kwargs, needle) -> None:
    with pytest.raises(ConfigError, match=needle):
        QuantizedElectromechEnv(**kwargs)


def test_reset_options_must_be_a_mapping_and_step_after_end_is_refused() -> None:
    env = QuantizedElectromechEnv(t_final=0.02, predefined_time=0.01, quantizer=None)
    with pytest.raises(ConfigError, match="mapping"):
        env.reset(options=[1, 2])
    with pytest.raises(ConfigError, match="observation bounds"):
        env.reset(options={"x0": [0.0, 0.0, 1e9]})
    env.reset(seed=0)
    for _ in range(2):
        *_, info = env.step(np.array([5.0], dtype=np.float32))
    assert info["quantizer_switches"] == 0  # no quantizer, no levels
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.array([0.0], dtype=np.float32))
    env.reset(seed=1)
    env.step(np.array([0.0], dtype=np.float32))  # fine again after reset


def test_empty_and_malformed_yaml(tmp_path) -> None:
    (tmp_path / "e.yaml").write_text("# only a comment\n")
    with pytest.raises(ConfigError, match="empty config"):
        load_yaml(tmp_path / "e.yaml")
    (tmp_path / "m.yaml").write_text("a: 1\n b: 2\n")
    with pytest.raises(ConfigError, match=r"m\.yaml, line 2"):
        load_yaml(tmp_path / "m.yaml")


# ---------------------------------------------------------------------------- configs by name


def test_configs_by_name_from_another_directory(tmp_path, monkeypatch) -> None:
    from agents.control import PredefinedTimeBackstepping
    from agents.paths import CONFIG_DIR, portable_path
    from agents.run_config import load_run_config

    monkeypatch.chdir(tmp_path)
    a = PredefinedTimeBackstepping.from_config("tuned")
    b = PredefinedTimeBackstepping.from_config("configs/controller/tuned.yaml")
    assert a.config == b.config and a.config.predefined_time == pytest.approx(14.68)
    assert load_run_config("paper").band > 0
    assert portable_path(CONFIG_DIR / "controller" / "tuned.yaml") == "configs/controller/tuned.yaml"
    out = tmp_path / "sim"
    assert main(["simulate", "--config", "tuned", "--out", str(out), "--t-final", "0.05",
                 "--no-figures", "--quiet"]) == 0
    assert str(tmp_path) not in (out / "resolved_config.yaml").read_text()
    assert "/work/" not in (out / "resolved_config.yaml").read_text()


def test_committed_resolved_configs_hold_no_absolute_paths() -> None:
    tracked = subprocess.run(["git", "ls-files", "results"], cwd=ROOT, capture_output=True,
                             text=True).stdout.split()
    if not tracked:
        pytest.skip("not a git checkout")
    for name in tracked:
        if not name.endswith("resolved_config.yaml"):
            continue
        f = ROOT / name
        text = f.read_text()
        for key in ("run_config:", "config_path:", "controller:"):
            for line in text.splitlines():
                if line.startswith(key):
                    assert not line.split(":", 1)[1].strip().startswith("/"), (f, line)
