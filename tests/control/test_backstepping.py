"""The controller (18)-(54) against hand-derived values, plus safety, batching and config."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents import BacksteppingConfig, Policy, PredefinedTimeBackstepping
from agents.control.rbf import phi_sq_sum
from agents.paths import PROJECT_ROOT as ROOT
from predef_env.config import ConfigError

PAPER_YAML = ROOT / "configs" / "controller" / "paper.yaml"
CENTRES = [-2.0, -1.2, -0.4, 0.4, 1.2, 2.0]  # 6 centres evenly on [-2, 2]
W = 2.0


def ctrl(**kw) -> PredefinedTimeBackstepping:
    return PredefinedTimeBackstepping(BacksteppingConfig(**kw))


M1 = dict(m=1, a=[1.0], d=[0.001], lam=[1.0], eta_hat0=[4.0])
M2 = dict(m=2, a=[1.0, 2.0], d=[0.001, 0.01], lam=[1.0, 0.07], eta_hat0=[4.0, 2.0])


# --- hand-derived references (plain math, written from NOTES.md) ---------------------------
def factor(v: float) -> float:
    """sum_c exp(-2 (v - c)^2 / w^2)."""
    return sum(math.exp(-2.0 * (v - c) ** 2 / W**2) for c in CENTRES)


def phi_sq_nodes(X: list[float]) -> float:
    """sum over all 6^q nodes of phi_k^2, phi_k = exp(-||X - c_k||^2 / w^2) (small q only)."""
    total = 0.0
    for node in itertools.product(CENTRES, repeat=len(X)):
        phi = math.exp(-sum((xi - ci) ** 2 for xi, ci in zip(X, node)) / W**2)
        total += phi * phi
    return total


def sig(v: float, a: float) -> float:
    return math.copysign(abs(v) ** a, v)


def step(chi, eta, P, a, d, lam, p, T, m, eps, switch=True):
    """One backstepping step: (zeta, nu-like value, eta_dot)."""
    tau2 = math.pi / (p * T)
    tau1 = (2 * m) ** p * tau2
    gamma = chi / (2 * a**2) * eta * P
    if abs(chi) >= eps or not switch:
        zeta = (gamma + tau1 / 2 ** (1 + p) * sig(chi, 1 + 2 * p)
                + tau2 / 2 ** (1 - p) * sig(chi, 1 - 2 * p))
    else:
        zeta = gamma
    nu = -chi * zeta**2 / math.sqrt(chi**2 * zeta**2 + d**2)
    eta_dot = (lam * chi**2 / (2 * a**2) * P - tau1 / lam**p * eta ** (1 + 2 * p)
               - tau2 * eta)
    return zeta, nu, eta_dot


# --- m = 1 ---------------------------------------------------------------------------------
def test_m1_literal_numbers_far_from_grid() -> None:
    # p = 1/4, T_j = 4 pi: tau2 = 1, tau1 = 2^(1/4). x1 = 100 is so far from the grid that
    # Phi^T Phi underflows to 0, so Gamma = 0 and growth = 0.
    c = ctrl(m=1, p=0.25, predefined_time=4 * math.pi, a=[1.0], d=[0.5], lam=[1.0],
             eta_hat0=[4.0], rho=None)
    assert c.tau2 == pytest.approx(1.0) and c.tau1 == pytest.approx(2**0.25)
    u, eta_dot, diag = c.control_law(0.0, np.array([100.0]), np.array([4.0]),
                                     np.array([0.0, 0.0]))
    # zeta = 2^(1/4)/2^(5/4) 100^(3/2) + 1/2^(3/4) 100^(1/2) = 500 + 10 * 2^(-3/4)
    zeta = 500.0 + 10.0 * 2**-0.75
    assert diag["phi_sq"][0] == 0.0
    assert diag["zeta"][0] == pytest.approx(zeta, rel=1e-13)
    # u = -chi zeta^2 / sqrt(chi^2 zeta^2 + d^2), kappa = 0
    assert u == pytest.approx(-zeta / math.sqrt(1 + (0.5 / (100 * zeta)) ** 2), rel=1e-13)
    # eta' = 0 - 2^(1/4) 4^(3/2) - 4 = -8 * 2^(1/4) - 4
    assert eta_dot[0] == pytest.approx(-8 * 2**0.25 - 4, rel=1e-13)
    assert diag["nu"].shape == (0,)


@pytest.mark.parametrize("x1", [0.3, -0.7, 0.1005])  # the last gives |chi| = 5e-4 < epsilon
def test_m1_hand_derived(x1: float) -> None:
    c = ctrl(**M1, rho=0.96)
    yr = [0.1, 0.5]
    eta = 1.5
    u, eta_dot, diag = c.control_law(0.0, np.array([x1]), np.array([eta]), np.array(yr))
    P = phi_sq_nodes([x1, yr[0], yr[1]])  # X_1 = [x1, y_r, y_r'] as printed, 6^3 nodes
    chi = x1 - yr[0]
    zeta, v, ed = step(chi, eta, P, 1.0, 0.001, 1.0, 0.07, 20.0, 1, 1e-3)
    kappa = (1 - 0.96) / (1 + 0.96)
    if abs(chi) < 1e-3:
        assert zeta == pytest.approx(chi / 2 * eta * P)  # only Gamma_1 below epsilon
    np.testing.assert_allclose(diag["phi_sq"], [P], rtol=1e-12)
    np.testing.assert_allclose(diag["chi"], [chi], rtol=1e-14)
    np.testing.assert_allclose(diag["zeta"], [zeta], rtol=1e-12)
    assert u == pytest.approx(v / (1 - kappa), rel=1e-12)
    np.testing.assert_allclose(eta_dot, [ed], rtol=1e-12)


def test_m1_x1_includes_eta_option() -> None:
    x, yr, eta = 0.3, [0.1, 0.5], 1.5
    plain = ctrl(**M1).control_law(0.0, np.array([x]), np.array([eta]), np.array(yr))[2]
    with_eta = ctrl(**M1, x1_includes_eta=True).control_law(
        0.0, np.array([x]), np.array([eta]), np.array(yr))[2]
    assert plain["phi_sq"][0] == pytest.approx(phi_sq_nodes([x, *yr]), rel=1e-12)
    assert with_eta["phi_sq"][0] == pytest.approx(phi_sq_nodes([x, *yr, eta]), rel=1e-12)


# --- m = 2 ---------------------------------------------------------------------------------
def hand_m2(x, eta, yr, switch=True, eps=1e-3):
    p, T, m = 0.07, 20.0, 2
    P1 = factor(x[0]) * factor(yr[0]) * factor(yr[1])  # X_1 = [x1, yr, yr']
    P2 = math.prod(factor(v) for v in [x[0], x[1], yr[0], yr[1], yr[2], eta[0], eta[1]])
    chi1 = x[0] - yr[0]
    zeta1, nu1, ed1 = step(chi1, eta[0], P1, 1.0, 0.001, 1.0, p, T, m, eps)
    chi2 = x[1] - nu1
    zeta2, v2, ed2 = step(chi2, eta[1], P2, 2.0, 0.01, 0.07, p, T, m, eps, switch)
    kappa = (1 - 0.96) / (1 + 0.96)
    return dict(u=v2 / (1 - kappa), eta_dot=[ed1, ed2], chi=[chi1, chi2], nu=[nu1],
                zeta=[zeta1, zeta2], phi_sq=[P1, P2])


def check_against(c, x, eta, yr, ref) -> None:
    u, eta_dot, diag = c.control_law(0.0, np.array(x), np.array(eta), np.array(yr))
    assert u == pytest.approx(ref["u"], rel=1e-11)
    np.testing.assert_allclose(eta_dot, ref["eta_dot"], rtol=1e-11)
    for key in ("chi", "nu", "zeta", "phi_sq"):
        np.testing.assert_allclose(diag[key], ref[key], rtol=1e-11, err_msg=key)


@pytest.mark.parametrize("x", [[0.2, -0.4], [-1.3, 2.5], [0.1, 0.0]])
def test_m2_hand_derived(x: list[float]) -> None:
    eta, yr = [1.0, 2.0], [0.1, 0.3, -0.2]  # x = [0.1, 0] gives chi_1 = 0 exactly
    check_against(ctrl(**M2), x, eta, yr, hand_m2(x, eta, yr))


def test_m2_chi2_below_epsilon_and_zeta_m_switch() -> None:
    eta, yr = [1.0, 2.0], [0.1, 0.3, -0.2]
    nu1 = hand_m2([0.2, 0.0], eta, yr)["nu"][0]
    x = [0.2, nu1 + 4e-4]  # |chi_2| = 4e-4 < epsilon
    on, off = hand_m2(x, eta, yr, switch=True), hand_m2(x, eta, yr, switch=False)
    assert abs(on["chi"][1]) < 1e-3 and on["zeta"][1] != off["zeta"][1]
    check_against(ctrl(**M2), x, eta, yr, on)
    check_against(ctrl(**M2, zeta_m_switch=False), x, eta, yr, off)


@pytest.mark.parametrize("m", [2, 3])
def test_network_inputs(m: int) -> None:
    """phi_sq_s equals Phi^T Phi of X_s = [x_1..x_s, y_r..y_r^(s), eta_1..eta_s] (s >= 2)."""
    rng = np.random.default_rng(m)
    c = PredefinedTimeBackstepping()
    if m == 2:
        c = ctrl(**M2)
    x, eta, yr = rng.normal(size=m), rng.uniform(0, 3, m), rng.normal(size=m + 1)
    diag = c.control_law(0.0, x, eta, yr)[2]
    centres = np.array(CENTRES)
    np.testing.assert_allclose(diag["phi_sq"][0], phi_sq_sum(np.r_[x[0], yr[:2]], centres, W))
    for s in range(2, m + 1):
        X = np.r_[x[:s], yr[: s + 1], eta[:s]]
        assert X.shape == (3 * s + 1,)
        np.testing.assert_allclose(diag["phi_sq"][s - 1], phi_sq_sum(X, centres, W), rtol=1e-13)


# --- batching, purity, reference -----------------------------------------------------------
def test_batched_equals_unbatched() -> None:
    rng = np.random.default_rng(0)
    c = PredefinedTimeBackstepping()
    n = 200
    X = rng.normal(size=(n, 3)) * rng.choice([1e-4, 1.0, 30.0], size=(n, 3))
    E = rng.uniform(0, 5, (n, 3))
    Y = rng.normal(size=(n, 4))
    u, ed, diag = c.control_law(0.0, X, E, Y)
    assert u.shape == (n,) and ed.shape == (n, 3)
    assert {k: v.shape for k, v in diag.items()} == {
        "chi": (n, 3), "nu": (n, 2), "zeta": (n, 3), "phi_sq": (n, 3), "eta_growth": (n, 3)}
    for i in range(n):
        ui, edi, di = c.control_law(0.0, X[i], E[i], Y[i])
        assert isinstance(ui, float)
        # numpy's SIMD exp/pow differ from libm by an ulp, so equal to rounding, not bitwise
        np.testing.assert_allclose(ui, u[i], rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(edi, ed[i], rtol=1e-12, atol=1e-300)
        for k in di:
            np.testing.assert_allclose(di[k], diag[k][i], rtol=1e-12, atol=1e-300)
    # broadcasting of leading dims: one eta for all rows, (2, n/2) batch
    u2 = c.control_law(0.0, X.reshape(2, n // 2, 3), E[0], Y.reshape(2, n // 2, 4))[0]
    u3 = c.control_law(0.0, X, np.broadcast_to(E[0], (n, 3)), Y)[0]
    np.testing.assert_allclose(u2.reshape(n), u3, rtol=1e-15)


def test_control_law_is_pure_and_uses_reference() -> None:
    c = PredefinedTimeBackstepping()
    before = c.eta_hat.copy()
    t = 0.7
    x, eta = np.array([0.1, 0.1, 0.1]), np.array([4.0, 2.0, 3.0])
    yr = np.array([math.sin(t), math.cos(t), -math.sin(t), -math.cos(t)])  # y_r = sin t
    a = c.control_law(t, x, eta)
    b = c.control_law(123.0, x, eta, yr)
    assert a[0] == pytest.approx(b[0], rel=1e-14)
    np.testing.assert_array_equal(c.eta_hat, before)
    assert c.last_diagnostics is None
    ts = np.array([0.0, 0.7, 2.0])
    ub = c.control_law(ts, np.tile(x, (3, 1)), eta)[0]
    assert ub.shape == (3,) and ub[1] == pytest.approx(a[0], rel=1e-12)


# --- numerical safety ----------------------------------------------------------------------
finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(x=st.lists(st.floats(-1e6, 1e6, **finite), min_size=3, max_size=3),
       eta=st.lists(st.floats(0.0, 1e8, **finite), min_size=3, max_size=3),
       yr=st.lists(st.floats(-1e3, 1e3, **finite), min_size=4, max_size=4))
def test_no_nan_for_extreme_finite_inputs(x, eta, yr) -> None:
    c = PredefinedTimeBackstepping()
    for args in ((np.array(x), np.array(eta), np.array(yr)),
                 (np.array([x]), np.array([eta]), np.array([yr]))):
        u, ed, diag = c.control_law(0.0, *args)
        assert np.all(np.isfinite(u)) and np.all(np.isfinite(ed))
        assert all(np.all(np.isfinite(v)) for v in diag.values())


@pytest.mark.parametrize("big", [1e300, np.finfo(float).max])
@pytest.mark.parametrize("kw", [{}, {"epsilon": 10.0, "eta_scheme": "euler"}])
def test_no_nan_at_float_limits(big: float, kw: dict) -> None:
    c = ctrl(**kw)
    cases = [([big, -big, big], [big, big, big], [-big, big, -big, big]),
             ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]),
             ([-big, 0.0, big], [-big, 1e-300, big], [big, 0.0, 0.0, -big])]
    for x, eta, yr in cases:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            u, ed, diag = c.control_law(0.0, np.array([x]), np.array([eta]), np.array([yr]))
        us, eds, _ = c.control_law(0.0, np.array(x), np.array(eta), np.array(yr))
        assert np.all(np.isfinite(u)) and np.isfinite(us)
        assert np.all(np.isfinite(ed)) and np.all(np.isfinite(eds))
        assert all(np.all(np.isfinite(v)) for v in diag.values())
        obs = np.r_[x, yr, 0.0, 0.0, 0.0]
        action, _ = c.predict(obs)
        assert np.all(np.isfinite(action)) and np.all(np.isfinite(c.eta_hat))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from([0.1, 1.0, 10.0, 1e3]),
       dt=st.sampled_from([0.001, 0.01, 0.5, 5.0]),
       scheme=st.sampled_from(["semi_implicit", "euler"]))
def test_eta_hat_stays_nonnegative(seed, scale, dt, scheme) -> None:
    c = ctrl(dt=dt, eta_scheme=scheme)
    rng = np.random.default_rng(seed)
    obs = rng.normal(0.0, scale, (400, 10))
    for o in obs:
        c.predict(o)
        assert np.all(c.eta_hat >= 0.0) and np.all(np.isfinite(c.eta_hat))
    c.reset()
    for _ in range(50):  # batched path, 4 envs
        c.predict(rng.normal(0.0, scale, (4, 10)))
        assert np.all(c.eta_hat >= 0.0) and c.eta_hat.shape == (4, 3)


def test_semi_implicit_is_consistent_with_ode() -> None:
    c = PredefinedTimeBackstepping()
    x, eta, yr = np.array([0.5, -0.2, 0.3]), np.array([4.0, 2.0, 3.0]), np.array([0, 1, 0, -1.0])
    _, ed, diag = c.control_law(0.0, x, eta, yr)
    for dt in (1e-3, 1e-4):
        new = c.advance_eta(eta, diag["eta_growth"], ed, dt)
        # one step: eta + dt eta' + O(dt^2)
        assert np.max(np.abs(new - (eta + dt * ed))) < 10 * dt**2 * (1 + np.max(np.abs(ed))) ** 2


# --- Policy interface ----------------------------------------------------------------------
def test_predict_shape_and_one_update_per_call() -> None:
    c = PredefinedTimeBackstepping.from_config(PAPER_YAML)
    assert isinstance(c, Policy)
    t = 0.3
    yr = [math.sin(t), math.cos(t), -math.sin(t), -math.cos(t)]
    obs = np.array([0.1, 0.1, 0.1, *yr, 0.1 - yr[0], t / 30.0, 0.0], dtype=np.float32)
    eta = c.eta_hat.copy()
    for _ in range(3):
        x, y = obs[:3].astype(float), obs[3:7].astype(float)
        u, ed, diag = c.control_law(999.0, x, eta, y)  # t ignored when yr is given
        expected = c.advance_eta(eta, diag["eta_growth"], ed)
        action, state = c.predict(obs)
        assert action.shape == (1,) and action.dtype == np.float32 and state is None
        assert action[0] == pytest.approx(np.float32(u), rel=1e-6)
        np.testing.assert_allclose(c.eta_hat, expected, rtol=1e-12)
        assert c.last_diagnostics is not None and "chi" in c.last_diagnostics
        eta = c.eta_hat.copy()
    # the time entry of the observation is never read
    c.reset()
    a1 = c.predict(obs)[0]
    c.reset()
    obs2 = obs.copy()
    obs2[8] = 0.9
    assert c.predict(obs2)[0] == a1


def test_reset_restores_eta_hat0() -> None:
    c = PredefinedTimeBackstepping()
    obs = np.r_[1.0, -1.0, 0.5, 0.0, 1.0, 0.0, -1.0, 1.0, 0.0, 0.0]
    for _ in range(10):
        c.predict(obs)
    assert not np.allclose(c.eta_hat, [4.0, 2.0, 3.0])
    c.reset(seed=123)
    np.testing.assert_array_equal(c.eta_hat, [4.0, 2.0, 3.0])
    assert c.last_diagnostics is None
    c.predict(obs)
    c.predict(obs, episode_start=np.array([True]))  # episode start resets before the step
    c2 = PredefinedTimeBackstepping()
    c2.predict(obs)
    np.testing.assert_allclose(c.eta_hat, c2.eta_hat)


def test_batched_predict() -> None:
    c = PredefinedTimeBackstepping()
    rng = np.random.default_rng(3)
    obs = rng.normal(size=(5, 10))
    action, _ = c.predict(obs)
    assert action.shape == (5, 1) and action.dtype == np.float32
    singles = []
    for o in obs:
        s = PredefinedTimeBackstepping()
        singles.append(s.predict(o)[0][0])
        np.testing.assert_allclose(c.eta_hat[len(singles) - 1], s.eta_hat, rtol=1e-12)
    np.testing.assert_allclose(action[:, 0], singles, rtol=1e-6)
    eta_before = c.eta_hat.copy()
    c.predict(obs, episode_start=np.array([False, True, False, False, False]))
    ref = PredefinedTimeBackstepping()
    ref.predict(obs[1])
    np.testing.assert_allclose(c.eta_hat[1], ref.eta_hat, rtol=1e-12)
    assert not np.allclose(c.eta_hat[0], eta_before[0])


# --- configuration -------------------------------------------------------------------------
def test_paper_yaml() -> None:
    cfg = BacksteppingConfig.from_yaml(PAPER_YAML)
    assert cfg.m == 3 and cfg.p == 0.07 and cfg.predefined_time == 20.0
    assert cfg.a == (1.0, 2.0, 2.0) and cfg.d == (0.001, 0.01, 0.01)
    assert cfg.lam == (1.0, 0.07, 0.01) and cfg.eta_hat0 == (4.0, 2.0, 3.0)
    assert cfg.rho == 0.96 and cfg.dt == 0.01
    assert (cfg.rbf.n_centres, cfg.rbf.low, cfg.rbf.high, cfg.rbf.width) == (6, -2.0, 2.0, 2.0)
    assert cfg.kappa == pytest.approx(0.04 / 1.96)
    assert cfg.tau2 == pytest.approx(math.pi / 1.4)
    assert cfg.tau1 == pytest.approx(6**0.07 * math.pi / 1.4)
    c = PredefinedTimeBackstepping.from_config(PAPER_YAML)
    np.testing.assert_array_equal(c.eta_hat, [4.0, 2.0, 3.0])
    assert BacksteppingConfig.from_dict(cfg.to_dict()) == cfg
    assert "lambda" in cfg.to_dict() and "lam" not in cfg.to_dict()


def test_rho_null_means_kappa_zero() -> None:
    assert BacksteppingConfig.from_dict({"rho": None}).kappa == 0.0


@pytest.mark.parametrize("data, match", [
    ({"p": 0.6}, r"^p must lie in \(0.0, 0.5\)"),
    ({"p": 0.0}, r"^p must"),
    ({"a": [1.0, -2.0, 2.0]}, r"a\[1\] must be > 0"),
    ({"d": [0.001, 0.01]}, r"d must have length m=3"),
    ({"lambda": [1.0, 0.0, 1.0]}, r"lambda\[1\] must be > 0"),
    ({"eta_hat0": [4.0, -1.0, 3.0]}, r"eta_hat0\[1\] must be >= 0"),
    ({"m": 2}, r"must have length m=2"),
    ({"m": 0}, r"^m must be an integer >= 1"),
    ({"predefined_time": -1.0}, r"^predefined_time must be > 0"),
    ({"epsilon": 0.0}, r"^epsilon must be > 0"),
    ({"rho": 1.0}, r"^rho must lie in \(0.0, 1.0\)"),
    ({"dt": 0.0}, r"^dt must be > 0"),
    ({"eta_scheme": "rk4"}, r"^eta_scheme must be one of"),
    ({"zeta_m_switch": "yes"}, r"^zeta_m_switch must be true or false"),
    ({"rbf": {"width": -1}}, r"^rbf.width must be > 0"),
    ({"rbf": {"sigma": 1}}, r"unknown key.*sigma"),
    ({"lam": [1.0, 1.0, 1.0]}, r"unknown key.*lam"),
    ({"a": 1.0}, r"^a must be a list"),
    ({"reference": {"kind": "triangle"}}, r"reference.kind"),
])
def test_config_errors_name_the_parameter(data, match) -> None:
    with pytest.raises(ConfigError, match=match):
        BacksteppingConfig.from_dict(data)


def test_unknown_key_in_yaml(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(PAPER_YAML.read_text() + "\ngain_k: 3.0\n")
    with pytest.raises(ConfigError, match=r"unknown key.*gain_k.*allowed keys.*lambda"):
        PredefinedTimeBackstepping.from_config(path)
