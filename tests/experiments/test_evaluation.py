"""CLI and library tests of the evaluation harness (agents.policy, agents.experiments evaluate,
montecarlo, compare, batch): tiny N, short horizons."""

from __future__ import annotations

import csv
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.cli import main
from agents.experiments.batch import run_batch
from agents.experiments.compare import compare
from agents.experiments.evaluate import episode_seeds, evaluate
from agents.experiments.montecarlo import load_x0_file, montecarlo, montecarlo_start_states
from agents.experiments.rollout import run_episode
from agents.learning import loader
from agents.outputs import read_json
from agents.paths import PROJECT_ROOT as ROOT
from agents.policy import load_policy, policy_label
from agents.run_config import load_run_config, make_controller, make_env
from predef_env.config import ConfigError

PAPER_CTRL = ROOT / "configs" / "controller" / "paper.yaml"
STATS = {"mean", "std", "median", "worst", "cvar10"}


def _write_run(tmp_path: Path, t_final: float = 1.0, T: float = 0.5, band: float = 0.05,
               plant: str = "dawson1994", name: str = "run.yaml") -> Path:
    path = tmp_path / name
    path.write_text(
        f"env:\n  plant: {plant}\n  quantizer: {{rho: 0.96, u_min: 0.99}}\n  dt: 0.01\n"
        f"  t_final: {t_final}\n  predefined_time: {T}\n  reference: sine\n"
        f"controller: {PAPER_CTRL}\nx0: [0.1, 0.1, 0.1]\nseed: 0\nband: {band}\n")
    return path


@pytest.fixture
def run_yaml(tmp_path: Path) -> Path:
    return _write_run(tmp_path)


def _read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


# ---------------------------------------------------------------------------------- evaluate


def test_evaluate_cli_writes_csv_and_summary(run_yaml: Path, tmp_path: Path) -> None:
    out = tmp_path / "ev"
    rc = main(["evaluate", "--policy", "analytic", "--config", str(run_yaml), "--episodes", "3",
               "--seed", "7", "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["n_episodes"] == 3 and s["policy"] == "analytic" and s["config"] == str(run_yaml)
    for key in ("iae", "rmse", "ise", "itae", "max_abs_error_after_T", "settling_time",
                "control_energy", "peak_abs_u", "quantizer_switches", "u_mean", "q_var"):
        assert set(s[key]) == STATS, key
    rows = _read_csv(out / "episodes.csv")
    assert len(rows) == 3
    assert {"seed", "x0_1", "x0_2", "x0_3", "iae", "settling_time", "diverged"} <= set(rows[0])
    assert [int(r["seed"]) for r in rows] == episode_seeds(7, 3)
    iae = [float(r["iae"]) for r in rows]
    assert s["iae"]["mean"] == pytest.approx(np.mean(iae))
    assert s["iae"]["worst"] == pytest.approx(max(iae))
    # start states come from the env's distribution U(-1, 1)^3, one per seed
    x0 = np.array([[float(r[f"x0_{j}"]) for j in (1, 2, 3)] for r in rows])
    assert np.all(np.abs(x0) <= 1.0) and len({tuple(v) for v in x0}) == 3


def test_evaluate_matches_run_episode(run_yaml: Path) -> None:
    s = evaluate("analytic", run_yaml, episodes=1, seed=3)
    cfg = load_run_config(run_yaml)
    env = make_env(cfg)
    traj = run_episode(env, make_controller(cfg, env), seed=episode_seeds(3, 1)[0])
    assert s["iae"]["mean"] == traj.metrics(cfg.band)["iae"]


def test_evaluate_deterministic(run_yaml: Path, tmp_path: Path) -> None:
    args = ["evaluate", "--config", str(run_yaml), "--episodes", "2", "--seed", "5", "--out"]
    main(args + [str(tmp_path / "a")])
    main(args + [str(tmp_path / "b")])
    a = (tmp_path / "a" / "summary.json").read_text()
    assert a == (tmp_path / "b" / "summary.json").read_text()
    assert (tmp_path / "a" / "episodes.csv").read_text() == (tmp_path / "b" / "episodes.csv").read_text()
    main(["evaluate", "--config", str(run_yaml), "--episodes", "2", "--seed", "6", "--out",
          str(tmp_path / "c")])
    assert json.loads(a)["iae"] != json.loads((tmp_path / "c" / "summary.json").read_text())["iae"]


def test_same_episodes_for_every_policy(run_yaml: Path, tmp_path: Path) -> None:
    evaluate("analytic", run_yaml, 2, 1, tmp_path / "a")
    evaluate(str(PAPER_CTRL), run_yaml, 2, 1, tmp_path / "b")
    ra, rb = _read_csv(tmp_path / "a" / "episodes.csv"), _read_csv(tmp_path / "b" / "episodes.csv")
    for a, b in zip(ra, rb):
        assert (a["seed"], a["x0_1"], a["x0_2"], a["x0_3"]) == (b["seed"], b["x0_1"], b["x0_2"], b["x0_3"])
        assert a["iae"] == b["iae"]  # same controller through two specs


def test_fixed_x0(run_yaml: Path) -> None:
    s = evaluate("analytic", run_yaml, 2, 0, fixed_x0=True)
    assert s["iae"]["std"] == 0.0  # same x0 and the deterministic sine reference


# ---------------------------------------------------------------------------------- resolver


def test_policy_resolver_errors(run_yaml: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    cfg = load_run_config(run_yaml)
    env = make_env(cfg)
    with pytest.raises(ConfigError, match="not found"):
        load_policy("no/such/policy", cfg, env)
    with pytest.raises(ConfigError, match="not found"):
        load_policy("missing.yaml", cfg, env)
    txt = tmp_path / "notes.txt"
    txt.write_text("x")
    with pytest.raises(ConfigError, match="neither"):
        load_policy(str(txt), cfg, env)
    bad = tmp_path / "bad.yaml"
    bad.write_text("p: 0.9\n")  # outside (0, 0.5)
    with pytest.raises(ConfigError):
        load_policy(str(bad), cfg, env)
    model_dir = tmp_path / "model"
    model_dir.mkdir()
    with pytest.raises(ConfigError, match="folder without a model"):
        load_policy(str(model_dir), cfg, env)
    (model_dir / "resolved_config.yaml").write_text("algo: ppo\n")
    with monkeypatch.context() as patch, pytest.raises(ConfigError, match="Stable-Baselines3"):
        patch.setitem(sys.modules, loader.__name__, None)  # import fails
        load_policy(str(model_dir), cfg, env)
    with pytest.raises(SystemExit) as exc:  # found while parsing (argparse exits)
        main(["evaluate", "--policy", "nope", "--config", str(run_yaml), "--episodes", "1",
              "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and "not found" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="unique"):
        compare(run_yaml, ["analytic", "analytic"], None, 1)


def test_model_directory_delegates_to_loader(run_yaml: Path, tmp_path: Path, monkeypatch) -> None:
    calls = []

    def load_run_policy(path, env, which):
        calls.append(Path(path))
        return make_controller(load_run_config(run_yaml), env)

    monkeypatch.setattr(loader, "load_run_policy", load_run_policy)
    model_dir = tmp_path / "ppo_run"
    model_dir.mkdir()
    (model_dir / "resolved_config.yaml").write_text("algo: ppo\n")  # the layout is checked
    s = evaluate(str(model_dir), run_yaml, 1, 0)
    assert calls == [model_dir] and s["policy"] == "ppo_run"
    assert s["iae"]["mean"] == evaluate("analytic", run_yaml, 1, 0)["iae"]["mean"]


def test_labels_and_run_config_as_policy(run_yaml: Path) -> None:
    assert policy_label("analytic") == "analytic"
    assert policy_label("configs/controller/pid.yaml") == "pid"
    assert policy_label("tuned=configs/tuned.yaml") == "tuned"
    assert policy_label("runs/ppo/") == "ppo"
    cfg = load_run_config(run_yaml)
    pol = load_policy(f"other={run_yaml}", cfg, make_env(cfg))  # a run config: its controller
    assert hasattr(pol, "eta_hat")


# ---------------------------------------------------------------------------------- Monte Carlo


def test_montecarlo_cli(run_yaml: Path, tmp_path: Path) -> None:
    out = tmp_path / "mc"
    rc = main(["montecarlo", "--config", str(run_yaml), "--n", "6", "--seed", "2", "--out", str(out)])
    assert rc == 0
    text = (out / "summary.json").read_text()
    s = json.loads(text)
    for key in ("settling_times", "predefined_time", "band", "fraction_settled_by_T", "norms",
                "diverged", "verdict"):
        assert key in s
    assert len(s["settling_times"]) == len(s["norms"]) == 6
    assert s["predefined_time"] == 0.5 and s["band"] == 0.05
    ts = np.array(s["settling_times"], dtype=float)
    assert s["fraction_settled_by_T"] == np.mean(ts <= 0.5)
    if np.isinf(ts).any():
        assert "Infinity" in text
    norms = np.array(s["norms"])
    assert np.all((norms >= 1e-2 - 1e-12) & (norms <= 3.0 + 1e-12))
    states = np.load(out / "start_states.npy")
    assert states.shape == (6, 6) and np.all((states[:, 3:] >= 0) & (states[:, 3:] <= 5))
    for png in ("settling_vs_norm.png", "settling_hist.png"):
        assert (out / png).stat().st_size > 1000
    assert json.loads((out / "timing.json").read_text())["wall_s"] > 0


def test_montecarlo_deterministic_and_band(run_yaml: Path) -> None:
    a = montecarlo(run_yaml, n=4, seed=1, plots=False)
    b = montecarlo(run_yaml, n=4, seed=1, plots=False)
    assert json.dumps(a) == json.dumps(b)
    wide = montecarlo(run_yaml, n=4, seed=1, band=50.0, plots=False)
    assert wide["fraction_settled_by_T"] == 1.0 and "HOLDS" in wide["verdict"]
    assert wide["settling_times"] == [0.01] * 4  # inside the band from the first sample on


def test_x0_file_npy_and_csv_keep_order(run_yaml: Path, tmp_path: Path) -> None:
    x0 = np.array([[0.5, -0.2, 0.1], [0.01, 0.0, 0.0], [-1.0, 0.3, 2.0]])
    np.save(tmp_path / "x0.npy", x0)
    with (tmp_path / "x0.csv").open("w") as fh:
        fh.write("# start states\nx1,x2,x3\n")
        for row in x0:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    out_npy, out_csv = tmp_path / "npy", tmp_path / "csv"
    assert main(["montecarlo", "--config", str(run_yaml), "--x0-file", str(tmp_path / "x0.npy"),
                 "--out", str(out_npy), "--no-plots", "--band", "0.5"]) == 0
    assert main(["montecarlo", "--config", str(run_yaml), "--x0-file", str(tmp_path / "x0.csv"),
                 "--out", str(out_csv), "--no-plots", "--band", "0.5"]) == 0
    a = read_json(out_npy / "summary.json")  # strict JSON: inf is the string "Infinity"
    b = read_json(out_csv / "summary.json")
    assert a["settling_times"] == b["settling_times"] and a["n"] == 3
    assert np.allclose(a["norms"], np.linalg.norm(x0, axis=1))
    # input order: the reversed file gives the reversed settling times
    np.save(tmp_path / "rev.npy", x0[::-1])
    c = montecarlo(run_yaml, x0_file=tmp_path / "rev.npy", band=0.5, plots=False)
    assert c["max_abs_error_after_T"] == pytest.approx(a["max_abs_error_after_T"][::-1], rel=1e-9)
    # each row matches a single-env episode of the controller with its configured eta_hat0
    cfg = load_run_config(run_yaml)
    env = make_env(cfg)
    for i, row in enumerate(x0):
        m = run_episode(env, make_controller(cfg, env), x0=row).metrics(0.5)
        assert a["settling_times"][i] == pytest.approx(m["settling_time"])
        assert a["max_abs_error_after_T"][i] == pytest.approx(m["max_abs_error_after_T"], rel=1e-6)


def test_x0_file_with_eta_and_errors(tmp_path: Path) -> None:
    arr = np.array([[0.1, 0.2, 0.3, 4.0, 2.0, 3.0]])
    np.save(tmp_path / "six.npy", arr)
    x0, eta = load_x0_file(tmp_path / "six.npy")
    assert x0.tolist() == [[0.1, 0.2, 0.3]] and eta.tolist() == [[4.0, 2.0, 3.0]]
    np.save(tmp_path / "bad.npy", np.zeros((2, 4)))
    with pytest.raises(ConfigError, match="shape"):
        load_x0_file(tmp_path / "bad.npy")
    np.save(tmp_path / "neg.npy", -arr)
    with pytest.raises(ConfigError, match=">= 0"):
        load_x0_file(tmp_path / "neg.npy")
    with pytest.raises(ConfigError, match="not found"):
        load_x0_file(tmp_path / "none.csv")


def test_batch_backends_agree(run_yaml: Path) -> None:
    cfg = load_run_config(run_yaml)
    x0, eta = montecarlo_start_states(5, 0)
    a = run_batch(cfg, x0, eta, vector="vector", band=0.3)
    b = run_batch(cfg, x0, eta, vector="serial", band=0.3)
    assert a.backend == "vector" and b.backend == "serial"
    np.testing.assert_allclose(a.e, b.e, rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(a.diverged, b.diverged)


def test_start_state_distribution() -> None:
    x0, eta = montecarlo_start_states(2000, 4)
    logn = np.log10(np.linalg.norm(x0, axis=1))
    assert logn.min() >= -2 - 1e-12 and logn.max() <= math.log10(3) + 1e-12
    # log-uniform: each decade about equally populated
    frac = np.mean(logn < -1)
    assert abs(frac - 1 / (math.log10(3) + 2)) < 0.05
    assert abs(np.mean(x0[:, 0] > 0) - 0.5) < 0.05 and eta.shape == (2000, 3)


# ---------------------------------------------------------------------------------- compare


def test_compare_cli(run_yaml: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "cmp"
    rc = main(["compare", "--config", str(run_yaml), "--policies", "analytic",
               f"again={PAPER_CTRL}", "--episodes", "2", "--out", str(out)])
    assert rc == 0
    md = (out / "table.md").read_text()
    assert "| analytic |" in md and "| again |" in md and "IAE" in md
    def cells(line: str) -> int:  # unescaped pipes only
        return len(re.findall(r"(?<!\\)\|", line))

    assert cells(md.splitlines()[1]) == cells(md.splitlines()[3])
    rows = _read_csv(out / "table.csv")
    assert [r["policy"] for r in rows] == ["analytic", "again"]
    assert rows[0]["IAE [rad s]"] == rows[1]["IAE [rad s]"]
    for name in ("error.png", "control.png", "analytic/summary.json", "again/episodes.csv"):
        assert (out / name).is_file()
    assert "analytic" in capsys.readouterr().out


def test_compare_counts_episodes_ended_at_a_limit(tmp_path: Path) -> None:
    """On an RL id the tuned controller drives the current limit, which ends its episodes (not
    a divergence): the table says so, and daggers its truncated time integrals."""
    from agents.experiments.compare import compare_markdown, ended_early_fraction

    task = ROOT / "configs" / "tasks" / "QuantizedElectromechRL-v0.yaml"
    rows = compare(task, [f"tuned={ROOT / 'configs' / 'controller' / 'tuned.yaml'}",
                          f"oracle={ROOT / 'configs' / 'controller' / 'oracle.yaml'}"], None, 3, 0)
    by = {r["policy"]: r for r in rows}
    assert ended_early_fraction(by["tuned"]) > 0 and by["tuned"]["diverged"] == 0
    assert ended_early_fraction(by["oracle"]) == 0
    # an episode ended at the limit does not count as settled, whatever it did before
    assert by["tuned"]["settled by T_j"] <= 1 - ended_early_fraction(by["tuned"]) + 1e-12
    md = compare_markdown(rows, 3, 0, str(task), 0.05)
    tuned_line = next(line for line in md.splitlines() if line.startswith("| tuned |"))
    oracle_line = next(line for line in md.splitlines() if line.startswith("| oracle |"))
    assert "†" in tuned_line and "†" not in oracle_line and "ended early" in md


# ---------------------------------------------------------------------------------- robustness


def test_robustness_script(run_yaml: Path, tmp_path: Path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "robustness", ROOT / "studies" / "reproduction" / "robustness.py")
    rob = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rob)
    assert set(rob.scenarios(load_run_config(run_yaml))) >= {"nominal", "param+-10%", "load dist.",
                                                              "noise low", "rho 0.9", "rho 0.8"}
    out = tmp_path / "rob"
    assert rob.main(["--config", str(run_yaml), "--episodes", "1", "--only", "nominal", "rho 0.8",
                     "--out", str(out)]) == 0
    rows = _read_csv(out / "table.csv")
    assert [r["scenario"] for r in rows] == ["nominal", "rho 0.8"]
    assert rows[0]["IAE [rad s]"] != rows[1]["IAE [rad s]"]
    assert "| rho 0.8 | analytic |" in (out / "table.md").read_text()
