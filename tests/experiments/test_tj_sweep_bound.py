"""``predef sweep-tj`` and ``predef bound``: Theorem 1's numbers, tiny sweeps, bad input (exit 2)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from agents.cli import main
from agents.control.backstepping import BacksteppingConfig
from agents.experiments.bound import delta_terms, reaching_time_bound, theorem1_bound
from agents.experiments.tj_sweep import check_tj_values, sweep_tj
from agents.paths import PROJECT_ROOT as ROOT
from predef_env.config import ConfigError

PAPER = ROOT / "configs" / "paper.yaml"
TUNED = ROOT / "configs" / "tuned.yaml"


# ------------------------------------------------------------------------------------ bound


def test_paper_constants_delta_and_residual_bound() -> None:
    cfg = BacksteppingConfig.from_yaml(ROOT / "configs" / "controller" / "paper.yaml")
    r = theorem1_bound(cfg, u_min=0.99)
    tau2 = math.pi / (0.07 * 20.0)
    printed = 4.5 + 0.021 + tau2 * 0.07 * 0.93 ** (0.93 / 0.07)  # sum a^2/2 + sum d + Lemma 5
    assert r["delta_as_printed"] == pytest.approx(printed, rel=1e-12)
    assert r["delta"] == pytest.approx(printed + 0.99**2 / 2, rel=1e-12)
    assert r["residual_bound"] == pytest.approx(math.sqrt(2 * 0.07 * 20 * r["delta"] / math.pi))
    assert r["residual_bound"] == pytest.approx(2.126, abs=1e-3)
    assert r["residual_bound_as_printed"] == pytest.approx(2.021, abs=1e-3)
    assert r["settling_time_bound"] == 20.0
    for key in ("eta_star", "approx_error", "u_min_term", "compact_set"):
        assert key in r["assumptions"]
    assert r["assumptions"]["eta_star"]["value"] == [0.0, 0.0, 0.0]


def test_tuned_set_bound_is_about_33_rad() -> None:
    cfg = BacksteppingConfig.from_yaml(ROOT / "configs" / "controller" / "tuned.yaml")
    assert theorem1_bound(cfg, 0.99)["residual_bound"] == pytest.approx(32.80, abs=0.01)


def test_unknown_constants_only_raise_the_bound() -> None:
    cfg = BacksteppingConfig()
    base = theorem1_bound(cfg, 0.99)["residual_bound"]
    assert theorem1_bound(cfg, 0.99, eta_star=[1, 1, 1])["residual_bound"] > base
    assert theorem1_bound(cfg, 0.99, approx_error=[0.1, 0.1, 0.1])["residual_bound"] > base
    assert theorem1_bound(cfg, None)["delta"] == theorem1_bound(cfg, None)["delta_as_printed"]
    with pytest.raises(ConfigError, match="eta_star"):
        delta_terms(0.07, 20.0, cfg.a, cfg.d, cfg.lam, eta_star=[1, 1])
    with pytest.raises(ConfigError, match="approx_error"):
        delta_terms(0.07, 20.0, cfg.a, cfg.d, cfg.lam, approx_error=[-1, 0, 0])


def test_reaching_time_bound_is_at_most_T() -> None:
    for v0 in (1e-3, 1.0, 1e3, 1e30):
        assert 0.0 <= reaching_time_bound(0.07, 20.0, 5.0, v0) <= 20.0
    assert reaching_time_bound(0.07, 20.0, 5.0, 1e-6) == 0.0  # already inside the residual set


def test_bound_cli_prints_json_with_measurement(capsys) -> None:
    assert main(["bound", "--config", str(PAPER), "--measure"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("delta", "residual_bound", "settling_time_bound", "assumptions"):
        assert key in out
    assert out["measured"]["max_abs_error_after_T"] == pytest.approx(7.19, abs=0.01)
    assert out["measured"]["bound_holds"] is False
    assert 0.0 < out["settling_time_bound_from_x0"] <= 20.0


def _classical_run(tmp_path: Path) -> Path:
    path = tmp_path / "classical_run.yaml"
    path.write_text(f"env: {{plant: dawson1994, t_final: 1.0}}\n"
                    f"controller: {ROOT / 'configs' / 'controller' / 'classical.yaml'}\n"
                    "x0: [0.1, 0.1, 0.1]\n")
    return path


def test_bound_and_sweep_reject_other_controllers(tmp_path: Path, capsys) -> None:
    run = _classical_run(tmp_path)
    assert main(["bound", "--config", str(run)]) == 2
    assert "predef bound: error:" in capsys.readouterr().err
    assert main(["sweep-tj", "--config", str(run), "--tj", "1", "--n", "1",
                 "--out", str(tmp_path / "x")]) == 2
    assert "predef sweep-tj: error:" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


# ------------------------------------------------------------------------------------ sweep-tj


@pytest.mark.parametrize("tj", [["0"], ["-1"], ["1", "nan"], ["inf"]])
def test_sweep_rejects_non_positive_tj_before_running(tj, tmp_path: Path, capsys) -> None:
    rc = main(["sweep-tj", "--config", str(TUNED), "--tj", *tj, "--n", "1",
               "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "predef sweep-tj: error:" in err and "T_j" in err
    assert not (tmp_path / "x").exists()


def test_sweep_rejects_empty_list(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["sweep-tj", "--config", str(TUNED), "--tj", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "--tj" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="at least one"):
        check_tj_values([])


def test_sweep_cli_writes_table_and_plot(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sweep"
    rc = main(["sweep-tj", "--config", str(TUNED), "--tj", "0.5", "1", "--hold", "pT",
               "--n", "3", "--t-final-after", "1", "--out", str(out)])
    assert rc == 0
    assert "| T_j [s] |" in capsys.readouterr().out
    for name in ("table.csv", "table.md", "summary.json", "tj_sweep.png"):
        assert (out / name).is_file(), name
    rows = list(csv.DictReader((out / "table.csv").open()))
    assert [float(r["T_j"]) for r in rows] == [0.5, 1.0]
    # hold pT: p T_j stays the config's, so tau2 = pi/(p T_j) is the same in every row
    p0T0 = 0.003304 * 14.68
    assert [float(r["p"]) for r in rows] == pytest.approx([p0T0 / 0.5, p0T0 / 1.0])
    assert float(rows[0]["tau2"]) == pytest.approx(float(rows[1]["tau2"]))
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["rows"][0]["T_s"]) == 3
    assert all(0.0 <= float(r["settled_by_Tj"]) <= 1.0 for r in rows)


def test_sweep_hold_p_and_inadmissible_rows() -> None:
    rows = sweep_tj(PAPER, [1.0, 20.0], hold="pT", n=1, t_final_after=0.5)
    assert rows[0]["status"].startswith("inadmissible")  # p = 0.07 * 20 / 1 = 1.4
    assert rows[1]["status"] == "ok" and rows[1]["p"] == pytest.approx(0.07)
    rows = sweep_tj(TUNED, [0.5], hold="p", n=2, t_final_after=0.5)
    assert rows[0]["p"] == pytest.approx(0.003304)
    assert rows[0]["tau2"] == pytest.approx(math.pi / (0.003304 * 0.5))
    assert rows[0]["t_final"] == pytest.approx(1.0)


def test_simulate_verdict_line_names_the_documented_finding() -> None:
    from agents.experiments.simulation import settling_verdict
    from agents.run_config import load_run_config

    bad = {"predefined_time": 20.0, "band": 0.05, "max_abs_error_after_T": 7.19,
           "settled_by_T": False}
    line = settling_verdict(bad, load_run_config(PAPER))
    assert line.startswith("settled by T_j = 20 s: no")
    assert "documented finding" in line and "docs/REPRODUCTION.md" in line
    good = {**bad, "predefined_time": 14.68, "max_abs_error_after_T": 0.0337,
            "settled_by_T": True}
    line = settling_verdict(good, load_run_config(TUNED))
    assert line.startswith("settled by T_j = 14.68 s: yes") and "documented" not in line
