"""Plant presets, derived quantities, and the held-input integrator against solve_ivp."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from predef_env.config import ConfigError
from predef_env.dynamics import HeldInputIntegrator
from predef_env.plant import PRESETS, StrictFeedbackPlant, make_plant


def test_paper_preset_derived_values():
    p = PRESETS["paper"]
    # M = J/Kt + m L0^2/(3Kt) + M0 L0^2/Kt + 2 M0 R0^2/(5Kt), Table 1 values.
    M = 1.625e-3 / 0.9 + 0.506 * 0.305**2 / 2.7 + 0.434 * 0.305**2 / 0.9 + 2 * 0.434 * 0.023**2 / 4.5
    assert p.M == pytest.approx(M, rel=1e-12)
    assert p.N / p.M == pytest.approx(86.7, abs=0.05)  # NOTES.md: 86.7 as printed
    assert p.c_R == pytest.approx(5.0 / (p.M * 6.0))
    d = PRESETS["dawson1994"]
    assert d.N / d.M == pytest.approx(35.5, abs=0.05)  # 35.5 with the L0 arm
    assert d.L == 25e-3 and d.c_R == pytest.approx(200.0)


def test_rhs_matches_printed_equations():
    plant = make_plant("paper")
    p = plant.params
    x = np.array([0.3, -0.7, 2.0])
    q = 1.5
    expect = [x[1], x[2] - p.N / p.M * math.sin(x[0]) - p.B / p.M * x[1],
              q - p.K_B / (p.M * p.L) * x[1] - p.R / (p.M * p.L) * x[2]]
    np.testing.assert_allclose(plant.rhs(x, q), expect, rtol=1e-13)
    g = plant.g(x)
    assert g[0] == 0.0
    np.testing.assert_allclose(g[1], expect[1] - x[2], rtol=1e-13)


def test_overrides_and_errors():
    plant = make_plant({"preset": "dawson1994", "L": 0.03})
    assert plant.params.L == 0.03 and plant.params.n_form == "consistent"
    with pytest.raises(ConfigError, match="preset"):
        make_plant("nope")
    with pytest.raises(ConfigError, match="bogus"):
        make_plant({"bogus": 1.0})
    with pytest.raises(ConfigError, match="plant.R"):
        make_plant({"R": -1.0})
    with pytest.raises(ConfigError, match="n_form"):
        make_plant({"n_form": "weird"})


def _reference_solution(plant, x0, qs, dt, d=0.0, j=1):
    x = np.array(x0, dtype=float)
    for q in qs:
        def f(t, z, q=q):
            out = plant.rhs(z, q)
            out[j] += d
            return out
        x = solve_ivp(f, (0.0, dt), x, method="DOP853", rtol=1e-13, atol=1e-14).y[:, -1]
    return x


@pytest.mark.parametrize("preset", ["paper", "dawson1994"])
@pytest.mark.parametrize("method", ["etdrk4", "rk4"])
def test_integrator_matches_solve_ivp(preset, method):
    plant = make_plant(preset)
    rng = np.random.default_rng(1)
    qs = rng.normal(0.0, 50.0, 150)  # a held input that jumps every sample
    x0 = [0.1, 0.1, 0.1]
    ref = _reference_solution(plant, x0, qs, 0.01)
    integ = HeldInputIntegrator(plant, 0.01, method=method)  # automatic sub-steps
    xb = np.array([x0])
    xs = list(x0)
    for q in qs:
        xb = integ.advance(xb, np.array([q]))
        xs = integ.advance_one(xs, q)
    assert np.linalg.norm(xb[0] - ref) / np.linalg.norm(ref) < 1e-6
    np.testing.assert_allclose(xs, xb[0], rtol=1e-12, atol=1e-14)


def test_integrator_with_held_disturbance():
    plant = make_plant("dawson1994")
    qs = np.linspace(-20, 20, 100)
    ref = _reference_solution(plant, [0.2, 0.0, 0.0], qs, 0.01, d=3.0)
    integ = HeldInputIntegrator(plant, 0.01)
    x = [0.2, 0.0, 0.0]
    for q in qs:
        x = integ.advance_one(x, q, 3.0)
    assert np.linalg.norm(np.array(x) - ref) / np.linalg.norm(ref) < 1e-6
    xb = np.array([[0.2, 0.0, 0.0]])
    for q in qs:
        xb = integ.advance(xb, np.array([q]), np.array([3.0]))
    np.testing.assert_allclose(xb[0], x, rtol=1e-12)


def test_general_strict_feedback_plant_same_code():
    # Order-2 plant x1' = x2 + 0.5 sin x1, x2' = q - x1^3: user-supplied g, no linear part.
    def g(x):
        out = np.zeros_like(x)
        out[..., 0] = 0.5 * np.sin(x[..., 0])
        out[..., 1] = -x[..., 0] ** 3
        return out

    plant = StrictFeedbackPlant(g, order=2, stiffness=3.0)
    qs = np.sin(np.arange(100) * 0.1)
    ref = _reference_solution(plant, [0.5, -0.2], qs, 0.01, j=0)
    integ = HeldInputIntegrator(plant, 0.01)
    x = integ.advance_one([0.5, -0.2], 0.0)  # generic path goes through the batch kernel
    assert len(x) == 2
    xb = np.array([[0.5, -0.2]])
    for q in qs:
        xb = integ.advance(xb, np.array([q]))
    assert np.linalg.norm(xb[0] - ref) / np.linalg.norm(ref) < 1e-6
    with pytest.raises(ConfigError, match="order"):
        StrictFeedbackPlant(g, order=0)


def test_bad_dt_and_substeps():
    plant = make_plant("paper")
    with pytest.raises(ValueError, match="dt"):
        HeldInputIntegrator(plant, 0.0)
    with pytest.raises(ValueError, match="substeps"):
        HeldInputIntegrator(plant, 0.01, substeps=0)
