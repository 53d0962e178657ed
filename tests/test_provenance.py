"""Every run directory a command writes holds provenance.json (argv as typed, the resolved
config, commit, versions, times) with portable paths; folders follow the umask; an unwritable
--out is refused before anything runs."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys

import pytest

from agents.cli import main
from agents.paths import PROJECT_ROOT
from agents.provenance import PROVENANCE_FILE, portable_values

TINY_EVAL = ["--config", "tuned", "--episodes", "1", "--seed", "3", "--quiet"]


def _provenance(folder):
    return json.loads((folder / PROVENANCE_FILE).read_text())


def test_evaluate_writes_provenance_with_argv_commit_versions_and_times(tmp_path):
    out = tmp_path / "ev"
    argv = ["evaluate", "--policy", "analytic", *TINY_EVAL, "--out", str(out)]
    assert main(argv) == 0
    rec = _provenance(out)
    assert rec["argv"][:3] == ["predef", "evaluate", "--policy"] and rec["argv"][-1] == str(out)
    assert rec["command"].startswith("predef evaluate --policy analytic")
    assert rec["config"]["env"] is not None  # the resolved run config
    assert set(rec["packages"]) >= {"numpy", "gymnasium"} and rec["python"].count(".") == 2
    assert rec["wall_s"] >= 0 and rec["started"] <= rec["ended"]
    if (PROJECT_ROOT / ".git").exists():
        assert len(rec["git"]["commit"]) == 40 and isinstance(rec["git"]["dirty"], bool)


@pytest.mark.parametrize("command", [
    ["simulate", "--config", "paper", "--t-final", "0.05", "--no-figures"],
    ["montecarlo", "--config", "tuned", "--n", "2", "--no-plots"],
    ["compare", "--config", "tuned", "--policies", "analytic", "zero", "--episodes", "1"],
    ["sweep-tj", "--config", "tuned", "--tj", "1", "--n", "2", "--no-plots", "--t-final-after", "0.5"],
], ids=lambda c: c[0])
def test_every_run_directory_has_provenance(tmp_path, command):
    out = tmp_path / "run"
    assert main([*command, "--out", str(out), "--quiet"]) == 0
    rec = _provenance(out)
    assert rec["argv"][1] == command[0] and "--out" in rec["argv"]


def test_paths_inside_the_project_are_recorded_relative(tmp_path):
    inside = str(PROJECT_ROOT / "configs" / "tuned.yaml")
    assert portable_values({"a": [inside, "x"], "b": str(tmp_path)}) == {
        "a": ["configs/tuned.yaml", "x"], "b": str(tmp_path)}  # outside: as given


def test_run_directories_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "ev"
        assert main(["evaluate", "--policy", "zero", *TINY_EVAL, "--out", str(out)]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into read-only folders")
def test_unwritable_out_is_refused_before_computing(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["evaluate", "--policy", "zero", *TINY_EVAL, "--out", str(ro / "ev")]) == 2
    finally:
        ro.chmod(0o700)
    assert "not writable" in capsys.readouterr().err and not (ro / "ev").exists()


def test_help_shows_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["montecarlo", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "number of random start states (default: 1000)" in text
    assert "(default: None)" not in text


def test_closed_stdout_ends_quietly():
    """``predef info | head -c 10``: no BrokenPipeError traceback, SIGPIPE's status."""
    code = "import sys; from agents.cli import main; sys.exit(main(['info']))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=PROJECT_ROOT)
    proc.stdout.close()  # the reader is gone before the command prints
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and "Traceback" not in err and "BrokenPipe" not in err
