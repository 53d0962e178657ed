"""``predef min-time``: the time-optimal bound against a bang-bang closed form and against
every controller's measured settling time; bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from agents.control._common import SampledModel
from agents.experiments.batch import run_batch
from agents.experiments.min_time import Limits, MinTimeSolver, min_time, min_times
from agents.experiments.montecarlo import montecarlo_start_states
from agents.experiments.seeding import episode_seeds
from agents.paths import PROJECT_ROOT as ROOT
from agents.run_config import load_run_config
from predef_env.config import ConfigError

pytest.importorskip("casadi")

DT = 0.01


def _double_integrator() -> SampledModel:
    """x1'' = a with a held over the period and observed as x3 (zero-order hold)."""
    Ad = np.array([[1.0, DT, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    Bd = np.array([DT * DT / 2, DT, 1.0])
    z = np.zeros(3)
    return SampledModel(a=0.0, b=0.0, c=0.0, r=0.0, M=1.0, dt=DT, A=np.zeros((3, 3)), Ad=Ad,
                        Bd=Bd, Gd=z, Bd1=z)


def _bang_bang(d: float, acc: float, band: float) -> float:
    """Minimum time from rest at distance d to |x| <= band for good, |x''| <= acc: full
    acceleration, then braking so as to enter the band at the speed sqrt(4 acc band) that
    can still stop inside it (pure acceleration when the band is that close)."""
    D = d - band
    if D <= 2 * band:
        return math.sqrt(2 * D / acc)
    return 2 * (math.sqrt(acc * D + 2 * acc * band) - math.sqrt(acc * band)) / acc


@pytest.mark.slow
def test_matches_the_bang_bang_closed_form_within_two_periods() -> None:
    acc, band, K = 20.0, 0.05, 110
    solver = MinTimeSolver(K, DT)
    for d in (0.12, 0.6, 2.0):
        t, upper, status, _ = solver.min_time(np.array([d, 0.0, 0.0]), np.zeros(K + 1),
                                              _double_integrator(), Limits(acc, math.inf, acc),
                                              band, 80)
        assert status == "ok"
        assert abs(t - _bang_bang(d, acc, band)) <= 2 * DT, d
        assert t <= upper <= t + DT


@pytest.mark.slow
def test_min_time_is_below_every_controllers_settling_time() -> None:
    cfg = load_run_config(ROOT / "configs" / "prescribed_time_rl.yaml").with_overrides(
        env={"t_final": 2.5, "predefined_time": 1.0})
    x0, _ = montecarlo_start_states(4, 1)
    seeds = episode_seeds(1, 4)
    tmin, status, stats = min_times(cfg, x0, seeds, t_max=1.0)
    assert status == ["ok"] * 4 and stats["solver_failures"] == 0
    assert np.all(tmin >= DT) and np.all(tmin < 0.5)
    for spec in ("analytic", str(ROOT / "configs" / "controller" / "oracle.yaml"),
                 str(ROOT / "configs" / "controller" / "pid.yaml")):
        ts = run_batch(cfg, x0, None, seeds, spec).settling_time
        assert np.all(ts >= tmin - DT - 1e-9), (spec, ts, tmin)


def test_x0_file_run_writes_summary_and_csv(tmp_path: Path) -> None:
    f = tmp_path / "x0.csv"
    f.write_text("x1,x2,x3\n0.0,0.0,0.0\n1.0,0.0,0.0\n")
    s = min_time(ROOT / "configs" / "prescribed_time_rl.yaml", x0_file=f, out=tmp_path / "out",
                 t_max=1.0, hold=0.3)
    assert s["n"] == 2 and s["solver_failures"] == 0
    assert s["min_times"][0] == pytest.approx(DT)  # y_r(0) = 0: in the band at the first sample
    assert 0.1 < s["min_times"][1] < 0.5
    on_disk = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert on_disk["min_times"] == s["min_times"]
    assert (tmp_path / "out" / "min_time.csv").read_text().count("\n") == 3


def test_unreachable_within_t_max_is_inf() -> None:
    cfg = load_run_config(ROOT / "configs" / "prescribed_time_rl.yaml")
    tmin, status, _ = min_times(cfg, np.array([[3.0, 0.0, 0.0]]), [0], t_max=0.05, hold=0.1)
    assert status == ["unreachable"] and math.isinf(tmin[0])


@pytest.mark.parametrize("kwargs, match", [
    ({"x0": [[0.0, 30.0, 0.0]]}, "beyond the limits"),  # faster than 26.7 rad/s
    ({"x0": [[0.0, 0.0, 80.0]]}, "beyond the limits"),  # 80 M = 5.1 A > 4.8 A
    ({"t_max": 0.0}, "t_max"),
    ({"hold": -1.0}, "hold"),
])
def test_bad_input_is_a_config_error(kwargs, match) -> None:
    cfg = load_run_config(ROOT / "configs" / "prescribed_time_rl.yaml")
    x0 = np.asarray(kwargs.pop("x0", [[0.5, 0.0, 0.0]]))
    with pytest.raises(ConfigError, match=match):
        min_times(cfg, x0, [0] * len(x0), **kwargs)


def test_compare_adds_the_gap_to_physics() -> None:
    from agents.experiments.compare import compare, compare_markdown

    cfg = load_run_config(ROOT / "configs" / "rl.yaml").with_overrides(
        env={"t_final": 1.5, "predefined_time": 1.0})
    oracle = str(ROOT / "configs" / "controller" / "oracle.yaml")
    rows = compare(cfg, [f"oracle={oracle}"], episodes=2, min_time=True)
    assert rows[0]["T_s < T_min - dt"] == 0
    assert 1.0 <= rows[0]["T_s/T_min median"] < 10.0
    assert "| T_s/T_min median |" in compare_markdown(rows, 2, 0, None, 0.05)


def test_cli_bad_start_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    from agents.cli import main

    bad = tmp_path / "x0.csv"
    bad.write_text("0.0,30.0,0.0\n")
    rc = main(["min-time", "--config", str(ROOT / "configs" / "prescribed_time_rl.yaml"),
               "--x0-file", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("predef min-time: error: start x0 = [0.0, 30.0, 0.0]")
    assert err.count("\n") == 1
