"""Baseline controllers (agents.control classical, pid, oracle): closed loops, accuracy, batching,
configs, formulas."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from agents import Policy
from agents.control import (
    CascadedPID,
    ClassicalBackstepping,
    ClassicalConfig,
    DiscreteFeedbackLinearization,
    build_controller,
)
from agents.experiments.rollout import run_episode
from agents.paths import PROJECT_ROOT as ROOT
from agents.run_config import load_run_config, make_controller, make_env
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError, load_yaml

CONTROLLERS = ROOT / "configs" / "controller"
CENTRES = [-2.0, -1.2, -0.4, 0.4, 1.2, 2.0]
QUANT = {"rho": 0.96, "u_min": 0.99}
KINDS = ("classical", "pid", "oracle")


def build(kind: str, env: QuantizedElectromechEnv, **overrides) -> object:
    """The controller of configs/controller/<kind>.yaml, matched to env like make_controller."""
    data = load_yaml(CONTROLLERS / f"{kind}.yaml")
    data.pop("kind")
    rho = getattr(env.quantizer, "rho", None)
    return build_controller({**data, **overrides, "kind": kind, "dt": env.dt, "rho": rho}, env)


def env_of(preset: str = "dawson1994", **kw) -> QuantizedElectromechEnv:
    return QuantizedElectromechEnv(**{"plant": preset, "quantizer": QUANT, **kw})


# --- closed loops ----------------------------------------------------------------------------
@pytest.mark.parametrize("preset", ["dawson1994", "paper"])
@pytest.mark.parametrize("kind", KINDS)
def test_closed_loop_runs_without_divergence(kind: str, preset: str) -> None:
    env = env_of(preset, t_final=5.0)
    # Model-based baselines get the simulated preset as their nominal model; the PID's gains are
    # tuned for dawson1994 (it is unstable on the paper preset, see pid.yaml), so it gets the
    # current loop re-placed by its own tuning rule there.
    over = {} if kind == "classical" else {"plant": preset}
    if kind == "pid" and preset == "paper":
        kp, ki = CascadedPID.current_loop_gains(env.plant.params.c_R, env.dt, 150.0)
        over["current"] = {"kp": kp, "ki": ki, "limit": 5e4}
    ctrl = build(kind, env, **over)
    assert isinstance(ctrl, Policy)
    tr = run_episode(env, ctrl, seed=0, x0=[0.1, 0.1, 0.1])
    assert not tr.diverged and len(tr.u) == 500
    assert np.all(np.isfinite(tr.x)) and np.all(np.isfinite(tr.u))
    assert np.max(np.abs(tr.x[:, 0])) < 20.0


def _error_after(kind: str, t_from: float = 3.0, **env_kw) -> tuple[float, object]:
    env = env_of("dawson1994", t_final=8.0, **env_kw)
    tr = run_episode(env, build(kind, env), seed=0, x0=[0.1, 0.1, 0.1])
    assert not tr.diverged
    return float(np.max(np.abs(tr.e[tr.t >= t_from]))), tr


def test_oracle_and_pid_track_sine_with_quantizer() -> None:
    # dawson1994, dt = 0.01, hysteresis quantizer, y_r = sin t, x0 = (0.1, 0.1, 0.1): measured
    # max |e| over t in [3, 8] s is 1.1e-4 rad (oracle) and 2.1e-4 rad (PID); bounds ~2.5x.
    e_oracle, tr = _error_after("oracle")
    e_pid, _ = _error_after("pid")
    assert e_oracle < 3e-4
    assert e_pid < 5e-4
    assert e_oracle < e_pid  # the oracle is the best-achievable row
    assert tr.quantizer_switches > 0


def test_oracle_exact_without_quantizer() -> None:
    # Started on the reference state, with no quantizer, only the O(dt^2) model floor of the
    # sampled design remains: measured 6.0e-5 rad at dt = 0.01 (1.4e-5 at dt = 0.005).
    env = env_of("dawson1994", t_final=5.0, quantizer=None)
    ctrl = build("oracle", env)
    b = env.plant.params.B / env.plant.params.M
    tr = run_episode(env, ctrl, x0=[0.0, 1.0, b])  # x_r(0) for y_r = sin t
    assert np.max(np.abs(tr.e)) < 1.5e-4


def test_classical_matches_paper_controller_structure_on_plant() -> None:
    # Same networks and adaptive structure: on the printed design values both stay bounded.
    env = env_of("dawson1994", t_final=5.0)
    tr = run_episode(env, build("classical", env), x0=[0.1, 0.1, 0.1])
    assert tr.eta_hat is not None and np.all(tr.eta_hat >= 0.0)


# --- batching ----------------------------------------------------------------------------------
def _random_obs(rng: np.random.Generator, n: int) -> np.ndarray:
    t = rng.uniform(0.0, 10.0, n)
    x = rng.uniform(-1.0, 1.0, (n, 3)) * [1.0, 3.0, 30.0]
    yr = np.stack([np.sin(t), np.cos(t), -np.sin(t), -np.cos(t)], axis=1)
    q = rng.uniform(-5e3, 5e3, n)
    return np.column_stack([x, yr, x[:, 0] - yr[:, 0], t / 20.0, q]).astype(np.float32)


@pytest.mark.parametrize("kind", KINDS)
def test_batched_predict_equals_per_row(kind: str) -> None:
    env = env_of("dawson1994")
    rng = np.random.default_rng(3)
    n, steps = 5, 4
    seq = [_random_obs(rng, n) for _ in range(steps)]
    batched = build(kind, env)
    rows = [build(kind, env) for _ in range(n)]
    for obs in seq:
        a, _ = batched.predict(obs)
        assert a.shape == (n, 1) and a.dtype == np.float32
        for i, c in enumerate(rows):
            ai, _ = c.predict(obs[i])
            assert ai.shape == (1,) and ai.dtype == np.float32
            np.testing.assert_allclose(a[i], ai, rtol=1e-6, atol=1e-6)
    # episode_start resets the flagged rows only: row 0 acts like a fresh controller.
    obs = _random_obs(rng, n)
    a, _ = batched.predict(obs, episode_start=np.array([True] + [False] * (n - 1)))
    fresh, _ = build(kind, env).predict(obs[0])
    np.testing.assert_allclose(a[0], fresh, rtol=1e-6, atol=1e-6)
    cont, _ = rows[1].predict(obs[1])
    np.testing.assert_allclose(a[1], cont, rtol=1e-6, atol=1e-6)
    # a different batch size needs reset() first; after it, any size works
    with pytest.raises(ValueError, match="reset"):
        batched.predict(_random_obs(rng, n + 1))
    batched.reset()
    assert batched.predict(_random_obs(rng, n + 1))[0].shape == (n + 1, 1)


# --- config --------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind, data, match", [
    ("classical", {"gains": [1, 2, 3]}, "gains"),
    ("classical", {"k": [1.0, -1.0, 1.0]}, r"k\[1\]"),
    ("classical", {"sigma": [1.0, 1.0]}, "sigma"),
    ("classical", {"p": 0.1}, r"unknown key\(s\) \['p'\]"),
    ("pid", {"velocity": {"kp": 1.0, "bogus": 2.0}}, "bogus"),
    ("pid", {"velocity": {"kp": -1.0}}, r"pid\.velocity\.kp"),
    ("pid", {"plant": "nonexistent"}, "preset"),
    ("pid", {"gravity_feedforward": "yes"}, "gravity_feedforward"),
    ("pid", {"kp": 1.0}, r"unknown key\(s\) \['kp'\]"),
    ("oracle", {"polez": [-1, -1, -1]}, "polez"),
    ("oracle", {"poles": [1.0, -1.0, -1.0]}, r"poles\[0\]"),
    ("oracle", {"poles": [-1.0, -1.0, -1.0, -1.0]}, "3 entries"),
    ("oracle", {"integral": True}, "4 entries"),
    ("oracle", {"discrete_poles": [1.5, 0.0, 0.0]}, r"discrete_poles\[0\]"),
    ("oracle", {"quantizer_error_feedback": 2.0}, "quantizer_error_feedback"),
    ("lqr", {}, "controller kind"),
])
def test_config_errors_name_the_key(kind: str, data: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        build_controller({**data, "kind": kind})


def test_order_and_plant_checks() -> None:
    env = env_of("dawson1994")
    with pytest.raises(ConfigError, match="m = 1"):
        build_controller({"kind": "classical", "m": 1, "k": [1.0], "sigma": [1.0], "a": [1.0],
                          "d": [0.1], "lambda": [1.0], "eta_hat0": [0.0]}, env)
    with pytest.raises(ConfigError, match="needs the environment"):
        build_controller({"kind": "oracle", "plant": "env"})
    # "env" takes the environment's nominal plant; a different nominal plant warns.
    paper = env_of("paper")
    assert build("pid", paper, plant="env").n_over_m == pytest.approx(86.698, rel=1e-4)
    with pytest.warns(UserWarning, match="mismatch"):
        build("oracle", paper)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build("oracle", paper, plant="paper")


def test_rollout_builds_baselines_from_run_config() -> None:
    for kind, cls in (("classical", ClassicalBackstepping), ("pid", CascadedPID),
                      ("oracle", DiscreteFeedbackLinearization)):
        cfg = load_run_config(ROOT / "configs" / "dawson1994.yaml")
        cfg.controller = f"controller/{kind}.yaml"
        env = make_env(cfg, t_final=0.5, dt=0.005, quantizer={"rho": 0.9, "u_min": 0.99})
        ctrl = make_controller(cfg, env)
        assert isinstance(ctrl, cls)
        assert ctrl.config.dt == 0.005 and ctrl.config.rho == 0.9
        assert not run_episode(env, ctrl, x0=cfg.x0).diverged
    assert ClassicalBackstepping.from_config(CONTROLLERS / "classical.yaml").kappa == pytest.approx(
        0.04 / 1.96)


def test_controllers_clamp_to_env_action_bound() -> None:
    env = env_of("dawson1994", u_max=2000.0)
    assert build("oracle", env).u_limit == 2000.0
    assert build("pid", env).loops[2].limit == 2000.0


# --- the classical law, by hand ----------------------------------------------------------------
def factor(v: float) -> float:
    return sum(math.exp(-2.0 * (v - c) ** 2 / 4.0) for c in CENTRES)


def classical(**kw) -> ClassicalBackstepping:
    base = dict(m=1, k=[3.0], sigma=[0.5], a=[1.5], d=[0.01], lam=[2.0], eta_hat0=[1.5],
                rho=0.96, dt=0.01)
    return ClassicalBackstepping(ClassicalConfig(**{**base, **kw}))


@pytest.mark.parametrize("x1", [0.7, 0.2001, -1.3])
def test_classical_m1_hand_derived(x1: float) -> None:
    c = classical()
    yr, eta = [0.2, 0.3], 1.5
    chi = x1 - yr[0]  # 0.2001 gives |chi| = 1e-4 < epsilon: no switch, k chi stays in
    P = factor(x1) * factor(yr[0]) * factor(yr[1])
    a, k, d, lam, sigma, kappa = 1.5, 3.0, 0.01, 2.0, 0.5, 0.04 / 1.96
    zeta = chi / (2 * a**2) * eta * P + k * chi
    u = -chi * zeta**2 / ((1 - kappa) * math.sqrt(chi**2 * zeta**2 + d**2))
    growth = lam * chi**2 / (2 * a**2) * P
    eta_dot = growth - sigma * eta
    for x, e_, y in ((np.array([x1]), np.array([eta]), np.array(yr)),
                     (np.array([[x1], [x1]]), np.array([[eta], [eta]]), np.array([yr, yr]))):
        u_, ed, diag = c.control_law(0.0, x, e_, y)
        np.testing.assert_allclose(u_, u, rtol=1e-12)
        np.testing.assert_allclose(ed[..., 0], eta_dot, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(diag["zeta"][..., 0], zeta, rtol=1e-12)
        np.testing.assert_allclose(diag["phi_sq"][..., 0], P, rtol=1e-12)
    # predict: u with eta^(0), then the semi-implicit step eta_1 = (eta + dt growth)/(1 + dt sigma)
    obs = np.array([x1, yr[0], yr[1], chi, 0.0, 0.0])
    action, _ = c.predict(obs)
    assert action[0] == pytest.approx(u, rel=1e-6)
    assert c.eta_hat[0] == pytest.approx((eta + 0.01 * growth) / (1 + 0.01 * sigma), rel=1e-12)
    ce = classical(eta_scheme="euler")
    ce.predict(obs)
    assert ce.eta_hat[0] == pytest.approx(max(eta + 0.01 * eta_dot, 0.0), rel=1e-12)


def test_classical_m2_virtual_control_enters_chi2() -> None:
    c = classical(m=2, k=[3.0, 4.0], sigma=[0.5, 0.25], a=[1.5, 2.0], d=[0.01, 0.02],
                  lam=[2.0, 0.5], eta_hat0=[1.5, 0.5], rho=None)
    x, eta, yr = [0.7, -0.4], [1.5, 0.5], [0.2, 0.3, -0.1]
    P1 = factor(x[0]) * factor(yr[0]) * factor(yr[1])
    P2 = P1 * factor(eta[0]) * factor(x[1]) * factor(yr[2]) * factor(eta[1])
    chi1 = x[0] - yr[0]
    z1 = chi1 / (2 * 1.5**2) * eta[0] * P1 + 3.0 * chi1
    nu1 = -chi1 * z1**2 / math.sqrt(chi1**2 * z1**2 + 0.01**2)
    chi2 = x[1] - nu1
    z2 = chi2 / (2 * 2.0**2) * eta[1] * P2 + 4.0 * chi2
    u = -chi2 * z2**2 / math.sqrt(chi2**2 * z2**2 + 0.02**2)  # rho None: kappa = 0
    u_, ed, diag = c.control_law(0.0, np.array(x), np.array(eta), np.array(yr))
    assert u_ == pytest.approx(u, rel=1e-12)
    assert diag["nu"][0] == pytest.approx(nu1, rel=1e-12)
    assert ed[1] == pytest.approx(0.5 * chi2**2 / (2 * 2.0**2) * P2 - 0.25 * eta[1], rel=1e-12)


# --- the oracle's sampled design ------------------------------------------------------------------
@pytest.mark.parametrize("preset", ["dawson1994", "paper"])
def test_oracle_discretisation_and_pole_placement(preset: str) -> None:
    c = DiscreteFeedbackLinearization({"plant": preset})
    A, dt = c.A, c.dt
    np.testing.assert_allclose(c.Ad, scipy.linalg.expm(A * dt), rtol=1e-12, atol=1e-14)

    def held(col: int, ramp: bool) -> np.ndarray:
        def f(s: float) -> np.ndarray:
            return scipy.linalg.expm(A * (dt - s))[:, col] * (s if ramp else 1.0)
        return scipy.integrate.quad_vec(f, 0.0, dt, epsabs=1e-16, epsrel=1e-12)[0]

    np.testing.assert_allclose(c.Bd, held(2, False), rtol=1e-9, atol=1e-16)
    np.testing.assert_allclose(c.Gd, held(1, False), rtol=1e-9, atol=1e-16)
    np.testing.assert_allclose(c.Bd1, held(2, True), rtol=1e-9, atol=1e-18)
    # Closed-loop poles of the secant error model at z = exp(-60 dt), whatever the state.
    rng = np.random.default_rng(0)
    x = rng.uniform(-2.0, 2.0, (6, 3))
    xr = rng.uniform(-1.0, 1.0, (6, 3))
    K = c.gains(x, xr)
    a = c.a
    for i in range(6):
        mu, mur = x[i, 0] + 0.5 * dt * x[i, 1], xr[i, 0] + 0.5 * dt * xr[i, 1]
        J = -a * (math.sin(mu) - math.sin(mur)) / (mu - mur)
        Ak = c.Ad + J * np.outer(c.Gd, [1.0, 0.5 * dt, 0.0])
        z = np.sort(np.linalg.eigvals(Ak - np.outer(c.Bd, K[i])).real)
        np.testing.assert_allclose(z, [math.exp(-0.6)] * 3, atol=2e-4)  # triple root: ~eps^(1/3)
    # With the error sum, four distinct discrete poles.
    ci = DiscreteFeedbackLinearization({"plant": preset, "integral": True,
                                        "discrete_poles": [0.1, 0.2, 0.3, 0.4]})
    K4 = ci.gains(x[:1], xr[:1])[0]
    mu, mur = x[0, 0] + 0.5 * dt * x[0, 1], xr[0, 0] + 0.5 * dt * xr[0, 1]
    J = -a * (math.sin(mu) - math.sin(mur)) / (mu - mur)
    A4 = np.zeros((4, 4))
    A4[:3, :3] = c.Ad + J * np.outer(c.Gd, [1.0, 0.5 * dt, 0.0])
    A4[3, 0], A4[3, 3] = dt, 1.0
    B4 = np.append(c.Bd, 0.0)
    z = np.sort(np.linalg.eigvals(A4 - np.outer(B4, K4)).real)
    np.testing.assert_allclose(z, [0.1, 0.2, 0.3, 0.4], atol=1e-7)


def test_oracle_reference_is_the_flat_inverse() -> None:
    c = DiscreteFeedbackLinearization({"plant": "dawson1994"})
    p = c.plant.params
    t = 0.7
    yr = np.array([[math.sin(t), math.cos(t), -math.sin(t), -math.cos(t)]])
    xr, qr = c.reference_state(yr)
    a, b, cc, r = p.N / p.M, p.B / p.M, p.K_B / (p.M * p.L), p.c_R
    x3 = -math.sin(t) + b * math.cos(t) + a * math.sin(math.sin(t))
    assert xr[0].tolist() == pytest.approx([math.sin(t), math.cos(t), x3], rel=1e-14)
    # q_r makes x3' of the plant equal d/dt x_r3 (numerically, by central differences)
    h = 1e-5
    def x3r(s: float) -> float:
        return -math.sin(s) + b * math.cos(s) + a * math.sin(math.sin(s))
    dx3 = (x3r(t + h) - x3r(t - h)) / (2 * h)
    assert qr[0] - cc * math.cos(t) - r * x3 == pytest.approx(dx3, rel=1e-7)


# --- the PID's tuning ----------------------------------------------------------------------------
def test_pid_yaml_follows_its_tuning_rule_and_margins() -> None:
    env = env_of("dawson1994")
    pid = build("pid", env)
    kp, ki = CascadedPID.current_loop_gains(200.0, 0.01, 150.0)
    assert pid.config.current.kp == pytest.approx(kp, rel=1e-3)
    assert pid.config.current.ki == pytest.approx(ki, rel=1e-3)
    assert np.abs(pid.linearized_poles()).max() < 0.98
    base = load_yaml(CONTROLLERS / "pid.yaml")
    for loop in ("position", "velocity", "current"):  # gain margin 2 both ways, per loop
        for f in (2.0, 0.5):
            data = {k: v for k, v in base.items() if k != "kind"}
            data[loop] = {**data[loop], "kp": data[loop]["kp"] * f, "ki": data[loop]["ki"] * f}
            assert np.abs(CascadedPID(data).linearized_poles()).max() < 1.0, (loop, f)
    # documented: the dawson1994 gains are unstable on the printed paper preset
    assert np.abs(pid.linearized_poles("paper")).max() > 1.0


def test_pid_anti_windup_and_feedforward() -> None:
    pid = CascadedPID({"current": {"kp": 19.8, "ki": 13960.0, "limit": 10.0}})
    obs = np.array([0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0])  # y_r = 0.5 ahead
    for _ in range(50):
        a, _ = pid.predict(obs)
    assert a[0] == pytest.approx(10.0)
    st = pid._state
    assert st["integral"][0, 2] == pytest.approx(0.0)  # the saturated loop never integrated
    assert st["integral"][0, 0] == pytest.approx(50 * 0.01 * 0.5)  # the outer one did
    # a loop mapping that leaves keys out keeps the tuned values of the others
    assert CascadedPID({"current": {"limit": 10.0}}).config.current.ki == 13960.0
    # Gravity feed-forward: at rest on the reference (all errors 0) x3_ref = (N/M) sin x1,
    # so with x3 equal to it the current loop sees no error and u = 0.
    g = CascadedPID({})
    x1 = 0.4
    x3 = g.n_over_m * math.sin(x1)
    a, _ = g.predict(np.array([x1, 0.0, x3, x1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert a[0] == pytest.approx(0.0, abs=1e-3)
