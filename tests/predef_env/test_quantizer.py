"""Tests of predef_env.quantizer: the hysteresis quantizer (12) and its memoryless ablations.

The table of (12) (NOTES.md, "Hysteresis quantizer (12)") is transcribed independently
below (``table_row``) and never uses the module's ``interval()``.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from predef_env.config import ConfigError
from predef_env.quantizer import (
    HysteresisQuantizer,
    IdentityQuantizer,
    LogarithmicQuantizer,
    UniformQuantizer,
    make_quantizer,
)

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])

OPTIONS = list(itertools.product(("signed", "magnitude"), ("table", "relay")))
RHO_UMIN = [(0.96, 0.99), (0.5, 1.0), (0.99, 0.3), (0.8, 2.5)]

# --- strategies ------------------------------------------------------------------------
# Wide values, small values around the dead zone and first levels, and fixed values that
# produce jumps across the dead zone and sign changes (e.g. -5 -> 0.5 -> -0.3).
_wide = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
_small = st.floats(min_value=-6.0, max_value=6.0, allow_nan=False, allow_infinity=False)
_special = st.sampled_from([0.0, -5.0, 0.5, -0.3, 5.0, -0.5, 0.3, 1e6, -1e6, 0.99, -0.99])
_value = st.one_of(_wide, _small, _special)
sequences = st.lists(_value, min_size=1, max_size=60)


def _levels_ok(q: float, rho: float, u_min: float, kappa: float) -> bool:
    """|q| is 0 or u_min rho^(1-i) or u_min rho^(1-i) (1+kappa) for some integer i >= 1."""
    a = abs(q)
    if a == 0.0:
        return True
    # candidate i from the logarithm, then check the neighbours exactly (rel. tol 1e-12)
    x = math.log(a / u_min) / -math.log(rho)  # a = u_min rho^-x  => i = 1 + x
    for i in range(max(1, int(math.floor(x)) - 1), int(math.ceil(x)) + 3):
        u_i = u_min * rho ** (1 - i)
        for lev in (u_i, u_i * (1.0 + kappa)):
            if math.isclose(a, lev, rel_tol=1e-12, abs_tol=0.0):
                return True
    return False


def _lemma7_distance(q: float, u: float, kappa: float) -> float:
    """Distance from q to {Gamma u : Gamma in [1-kappa, 1+kappa]}."""
    lo, hi = sorted(((1.0 - kappa) * u, (1.0 + kappa) * u))
    if q < lo:
        return lo - q
    if q > hi:
        return q - hi
    return 0.0


# --- 1. level set -------------------------------------------------------------------------
@pytest.mark.parametrize("direction,memory", OPTIONS)
@SETTINGS
@given(us=sequences, pair=st.sampled_from(RHO_UMIN))
def test_outputs_lie_in_level_set(direction, memory, pair, us):
    rho, u_min = pair
    Q = HysteresisQuantizer(rho=rho, u_min=u_min, direction=direction, memory=memory)
    kappa = (1 - rho) / (1 + rho)
    assert math.isclose(Q.kappa, kappa, rel_tol=1e-15)
    for u in us:
        q = Q(u)
        assert _levels_ok(q, rho, u_min, kappa), (u, q)
        # output carries the sign of u (or is 0)
        assert q == 0.0 or math.copysign(1.0, q) == math.copysign(1.0, u)


# --- 2. Lemma 7 -----------------------------------------------------------------------------
@pytest.mark.parametrize("direction,memory", OPTIONS)
@SETTINGS
@given(us=sequences, pair=st.sampled_from(RHO_UMIN))
def test_lemma7_every_sample(direction, memory, pair, us):
    rho, u_min = pair
    Q = HysteresisQuantizer(rho=rho, u_min=u_min, direction=direction, memory=memory)
    kappa = (1 - rho) / (1 + rho)
    for u in us:
        q = Q(u)
        slack = 1e-9 * max(abs(u), u_min)
        assert _lemma7_distance(q, u, kappa) <= u_min + slack, (u, q)


def test_lemma7_dead_zone_jump_example():
    """The docstring's example: -5 -> +0.5 must not hold Q = -5 (Lemma 7)."""
    for direction, memory in OPTIONS:
        Q = HysteresisQuantizer(direction=direction, memory=memory)
        outs = [Q(u) for u in (-5.0, 0.5, -0.3)]
        assert outs[1] == 0.0 and outs[2] == 0.0, (direction, memory, outs)
        assert outs[0] < 0


@SETTINGS
@given(us=sequences, step=st.sampled_from([0.1, 1.0, 3.7]))
def test_lemma7_uniform_and_logarithmic(us, step):
    U = UniformQuantizer(step=step)
    L = LogarithmicQuantizer(rho=0.96, u_min=0.99)
    for u in us:
        qu = U(u)
        assert abs(qu - u) <= step / 2 * (1 + 1e-9) + 1e-9 * abs(u)
        ql = L(u)
        assert _lemma7_distance(ql, u, L.kappa) <= L.u_min * (1 + 1e-9) + 1e-9 * abs(u)


# --- 3. sweeps against an independent transcription of the table (12) ---------------------
def table_row(a: float, rising: bool, rho: float, u_min: float):
    """Value of the rows of (12) for |u| = a >= 0 (magnitude), or None for 'hold'.

    Direct transcription, u_i = rho^(1-i) u_min, kappa = (1-rho)/(1+rho).
    """
    k = (1 - rho) / (1 + rho)
    if rising:  # u' > 0
        if u_min / (1 + k) <= a <= u_min:
            return 0.0
    else:  # u' < 0
        if 0 <= a < u_min / (1 + k):
            return 0.0
    us = _u_i(rho, u_min)
    # start the loop a couple of indices below a = u_min rho^(1-i) (speed only; the rows
    # below are all < a so skipping them changes nothing)
    i = 1 if a <= u_min else max(1, int(math.log(a / u_min) / -math.log(rho)) - 2)
    while True:
        u_i = us[i]
        if u_i / (1 + k) > a:
            return None  # below every remaining row (only the rising dead zone: hold)
        if rising:
            if u_i < a <= u_i / (1 - k):
                return u_i
            if u_i / (1 - k) < a <= u_i * (1 + k) / (1 - k):
                return u_i * (1 + k)
        else:
            if u_i / (1 + k) < a <= u_i:
                return u_i
            if u_i < a <= u_i / (1 - k):
                return u_i * (1 + k)
        i += 1


@functools.cache
def _u_i(rho: float, u_min: float) -> list:
    """[None, u_1, u_2, ...] with u_i = rho^(1-i) u_min, up to well above 1e4."""
    out, i = [None], 1
    while True:
        out.append(rho ** (1 - i) * u_min)
        if out[-1] > 1e4:
            return out
        i += 1


@functools.cache
def _thresholds(rho: float, u_min: float) -> np.ndarray:
    k = (1 - rho) / (1 + rho)
    us = _u_i(rho, u_min)[1:]
    return np.sort(np.array([u_min / (1 + k)] + us + [x / (1 - k) for x in us]))


def _near_threshold(a: float, rho: float, u_min: float, tol: float = 1e-9) -> bool:
    ths = _thresholds(rho, u_min)
    j = int(np.searchsorted(ths, a))
    return any(abs(a - ths[m]) <= tol * max(1.0, ths[m]) for m in (j - 1, j) if 0 <= m < ths.size)


def _sweep(lo: float, hi: float, n: int) -> np.ndarray:
    # irrational-ish step and offset: no sample on a threshold (checked below)
    return lo + (hi - lo) * (np.arange(n) + 0.5 * math.sqrt(2) - 0.5) / (n - 1)


SWEEP_N = 6007


@pytest.mark.parametrize("memory", ["table", "relay"])
@pytest.mark.parametrize("direction", ["signed", "magnitude"])
@pytest.mark.parametrize("rho,u_min", [(0.96, 0.99), (0.5, 1.0), (0.99, 0.3)])
def test_rising_then_falling_positive_sweep(direction, memory, rho, u_min):
    Q = HysteresisQuantizer(rho=rho, u_min=u_min, direction=direction, memory=memory)
    up = _sweep(0.0, 50.0, SWEEP_N)
    up = up[up > 0]
    checked = 0
    for u in up:
        q = Q(float(u))
        if _near_threshold(u, rho, u_min):
            continue
        exp = table_row(u, True, rho, u_min)
        if exp is None:
            exp = 0.0  # rising from u_{-1}=0 inside the dead zone: held 0
        assert q == pytest.approx(exp, rel=1e-12, abs=0.0), (u, q, exp)
        checked += 1
    assert checked > SWEEP_N * 0.9
    # falling back down from the top of the rising sweep
    down = up[::-1][1:]
    k = (1 - rho) / (1 + rho)
    crossed = memory == "table"
    top = float(up[-1])
    for u in down:
        q = Q(float(u))
        if not crossed:
            # relay keeps the rising level until |u| leaves its interval
            if u <= _interval_lower(top, rho, u_min):
                crossed = True
            else:
                continue
        if _near_threshold(u, rho, u_min):
            continue
        exp = table_row(u, False, rho, u_min)
        assert exp is not None
        assert q == pytest.approx(exp, rel=1e-12, abs=0.0), (u, q, exp, k)


def _interval_lower(a: float, rho: float, u_min: float) -> float:
    """Largest threshold strictly below a (thresholds: u_min/(1+k), u_i, u_i/(1-k))."""
    k = (1 - rho) / (1 + rho)
    best = u_min / (1 + k)
    i = 1
    while True:
        u_i = rho ** (1 - i) * u_min
        for t in (u_i, u_i / (1 - k)):
            if t < a:
                best = max(best, t)
        if u_i > a:
            return best
        i += 1


@pytest.mark.parametrize("memory", ["table", "relay"])
@pytest.mark.parametrize("rho,u_min", [(0.96, 0.99), (0.5, 1.0)])
def test_negative_sweep_signed_conditions_on_u_prime(memory, rho, u_min):
    """direction='signed' (as printed): u decreasing 0 -> -50 uses the u'<0 rows by |u|,
    then u increasing -50 -> 0 uses the u'>0 rows by |u| (the loop runs the other way)."""
    Q = HysteresisQuantizer(rho=rho, u_min=u_min, direction="signed", memory=memory)
    down = -_sweep(0.0, 50.0, SWEEP_N)
    down = down[down < 0]
    for u in down:
        q = Q(float(u))
        a = -u
        if _near_threshold(a, rho, u_min):
            continue
        if memory == "relay":
            # relay is not the printed table: its output only has to be one of the two
            # rows' values of the current interval (it leaves a level only when |u| leaves
            # the set where that level is a row value)
            vals = {table_row(a, False, rho, u_min), table_row(a, True, rho, u_min) or 0.0}
            assert any(abs(-q - v) <= 1e-12 * v for v in vals), (u, q, vals)
            continue
        exp = table_row(a, False, rho, u_min)
        assert exp is not None
        assert q == pytest.approx(-exp if exp else 0.0, rel=1e-12, abs=0.0), (u, q, exp)
    if memory != "table":
        return
    back = down[::-1][1:]
    for u in back:
        q = Q(float(u))
        a = -u
        if _near_threshold(a, rho, u_min):
            continue
        exp = table_row(a, True, rho, u_min)
        if exp is None:
            exp = 0.0  # module reading (c): 0 in the rising dead zone
        assert q == pytest.approx(-exp if exp else 0.0, rel=1e-12, abs=0.0), (u, q, exp)


@pytest.mark.parametrize("memory", ["table", "relay"])
def test_negative_sweep_magnitude_is_odd(memory):
    up = _sweep(0.0, 50.0, 5003)
    path = np.concatenate([up, up[::-1], up[:2000]])
    Qp = HysteresisQuantizer(direction="magnitude", memory=memory)
    Qn = HysteresisQuantizer(direction="magnitude", memory=memory)
    for u in path:
        assert Qn(-float(u)) == -Qp(float(u))


@pytest.mark.parametrize("memory", ["table", "relay"])
@SETTINGS
@given(us=sequences)
def test_magnitude_odd_symmetry_arbitrary_paths(memory, us):
    Qp = HysteresisQuantizer(direction="magnitude", memory=memory)
    Qn = HysteresisQuantizer(direction="magnitude", memory=memory)
    for u in us:
        assert Qn(-u) == -Qp(u)


# --- 4. hysteresis vs memoryless on a noisy signal -------------------------------------------
def _noisy_signal():
    rng = np.random.default_rng(12345)
    k = np.arange(5000)
    return 10.0 + 3.0 * np.sin(0.01 * k) + rng.normal(0.0, 0.05, size=k.size)


def test_switch_counts_noisy_signal():
    u = _noisy_signal()
    relay = HysteresisQuantizer(memory="relay")
    table = HysteresisQuantizer(memory="table")
    log = LogarithmicQuantizer()
    for x in u:
        relay(float(x))
        table(float(x))
        log(float(x))
    # measured (seed 12345, rho 0.96, u_min 0.99): relay 492, logarithmic 628, table 2520
    print(f"switches: relay={relay.switches} logarithmic={log.switches} table={table.switches}")
    assert relay.switches < log.switches
    # the literal table reading switches on every reversal of direction inside an interval,
    # so on a noisy signal it chatters more than the memoryless quantizer
    assert table.switches > log.switches


# --- 5. batched == scalar ------------------------------------------------------------------
# Outputs are compared EXACTLY: both paths read the same level table (_LevelTable), so
# the levels are bit-identical (numpy's and Python's ``**`` can differ by 1 ulp).
def _factories():
    fs = [(f"hyst-{d}-{m}", lambda d=d, m=m: HysteresisQuantizer(direction=d, memory=m)) for d, m in OPTIONS]
    fs += [(f"hyst-{d}-{m}-rho0.5", lambda d=d, m=m: HysteresisQuantizer(0.5, 1.3, d, m)) for d, m in OPTIONS]
    fs += [
        ("log", lambda: LogarithmicQuantizer()),
        ("log-0.5", lambda: LogarithmicQuantizer(rho=0.5, u_min=0.7)),
        ("uniform", lambda: UniformQuantizer(step=0.37)),
        ("identity", lambda: IdentityQuantizer()),
    ]
    return fs


FACTORIES = _factories()
_IDS = [n for n, _ in FACTORIES]

_rows = st.lists(st.tuples(*[st.one_of(_wide, _small, _special)] * 5), min_size=1, max_size=40)


def _compare_batch_scalar(name, factory, U):
    scalars = [factory() for _ in range(5)]
    B = factory()
    state = B.init_batch(5)
    for row in U:
        qb = np.array(B.batch(row.copy(), state), dtype=float)
        qs = np.array([s(float(x)) for s, x in zip(scalars, row)])
        if isinstance(B, HysteresisQuantizer):
            codes = np.array([s._code for s in scalars])
            assert np.array_equal(state["code"], codes), (name, row, state["code"], codes)
        assert np.array_equal(qb, qs), (name, row, qb, qs)


@pytest.mark.parametrize("name,factory", FACTORIES, ids=_IDS)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rows=_rows)
def test_batch_equals_scalar(name, factory, rows):
    U = np.array(rows, dtype=float)  # (T, 5)
    _compare_batch_scalar(name, factory, U)


def _fixed_paths():
    rng = np.random.default_rng(7)
    T = 900
    t = np.arange(T)
    return np.stack(
        [
            20 * np.sin(0.003 * t),
            10 + 3 * np.sin(0.01 * t) + rng.normal(0, 0.05, T),
            np.repeat(rng.uniform(-8, 8, T // 3), 3),  # repeats (hold)
            rng.choice([-5.0, 0.5, -0.3, 0.0, 2.0, 1e3], T),  # dead-zone jumps, sign changes
            rng.normal(0, 50, T),
        ],
        axis=1,
    )


@pytest.mark.parametrize("name,factory", FACTORIES, ids=_IDS)
def test_batch_equals_scalar_fixed_paths(name, factory):
    """Deterministic long paths: sweeps, dead-zone jumps, sign changes, repeats."""
    _compare_batch_scalar(name, factory, _fixed_paths())


def test_batch_exactly_equals_scalar_hysteresis_large_u():
    S, B = HysteresisQuantizer(), HysteresisQuantizer()
    state = B.init_batch(1)
    qs = S(485926.0)
    qb = float(B.batch(np.array([485926.0]), state)[0])
    assert state["code"][0] == S._code
    assert qb == qs  # bit-identical levels (one shared table)


def test_batch_exactly_equals_scalar_logarithmic_large_u():
    S, B = LogarithmicQuantizer(), LogarithmicQuantizer()
    qb = float(B.batch(np.array([992918.0]), B.init_batch(1))[0])
    assert qb == S(992918.0)


@pytest.mark.parametrize("memory", ["table", "relay"])
def test_batch_equals_scalar_magnitude_exact_sign_flip(memory):
    """u = 5 -> -5 under the magnitude reading: |u| passed through 0, so the rising row."""
    S = HysteresisQuantizer(direction="magnitude", memory=memory)
    B = HysteresisQuantizer(direction="magnitude", memory=memory)
    state = B.init_batch(1)
    for u in (5.0, -5.0):
        qs = S(u)
        qb = B.batch(np.array([u]), state)[0]
        assert qb == qs, (u, qs, qb)


# --- 6. reset and hold ------------------------------------------------------------------------
@pytest.mark.parametrize("direction,memory", OPTIONS)
@SETTINGS
@given(history=sequences, us=sequences)
def test_reset_behaves_as_fresh(direction, memory, history, us):
    Q = HysteresisQuantizer(direction=direction, memory=memory)
    for u in history:
        Q(u)
    Q.reset()
    assert Q.switches == 0 and Q.output == 0.0
    F = HysteresisQuantizer(direction=direction, memory=memory)
    for u in us:
        assert Q(u) == F(u)
    assert Q.switches == F.switches


@pytest.mark.parametrize("direction,memory", OPTIONS)
def test_first_sample_after_reset_uses_u_minus1_zero(direction, memory):
    rho, u_min = 0.96, 0.99
    Q = HysteresisQuantizer(rho, u_min, direction=direction, memory=memory)
    for u in (7.3, 1e3, 0.991, 2.02, 0.5):
        for sign in (1.0, -1.0):
            Q(-40.0)
            Q(33.0)
            Q.reset()
            assert Q.switches == 0
            q = Q(sign * u)
            # from u_{-1}=0: |u| grew, so u' > 0 for u > 0 (both readings); for u < 0
            # the signed reading has u' < 0, the magnitude reading d|u| > 0
            rising = sign > 0 or direction == "magnitude"
            exp = table_row(u, rising, rho, u_min)
            exp = 0.0 if exp is None else exp
            assert q == pytest.approx(sign * exp if exp else 0.0, rel=1e-12, abs=0.0)
            assert Q.switches == (1 if exp else 0)


@pytest.mark.parametrize("direction,memory", OPTIONS)
@SETTINGS
@given(us=sequences, reps=st.integers(min_value=1, max_value=4))
def test_hold_when_u_repeats(direction, memory, us, reps):
    Q = HysteresisQuantizer(direction=direction, memory=memory)
    for u in us:
        q = Q(u)
        n = Q.switches
        for _ in range(reps):
            assert Q(u) == q
        assert Q.switches == n


# --- 7. errors -------------------------------------------------------------------------------
@pytest.mark.parametrize("rho", [0.0, 1.0, 1.5, -0.1, float("nan")])
def test_bad_rho(rho):
    for cls in (HysteresisQuantizer, LogarithmicQuantizer):
        with pytest.raises(ConfigError, match="rho"):
            cls(rho=rho, u_min=0.99)
    with pytest.raises(ConfigError, match="rho"):
        make_quantizer({"rho": rho})


@pytest.mark.parametrize("u_min", [0.0, -1.0, -1e-12])
def test_bad_u_min(u_min):
    for cls in (HysteresisQuantizer, LogarithmicQuantizer):
        with pytest.raises(ConfigError, match="u_min"):
            cls(rho=0.9, u_min=u_min)
    with pytest.raises(ConfigError, match="u_min"):
        make_quantizer({"rho": 0.9, "u_min": u_min})


def test_bad_choices_and_keys():
    with pytest.raises(ConfigError, match="direction"):
        HysteresisQuantizer(direction="up")
    with pytest.raises(ConfigError, match="memory"):
        HysteresisQuantizer(memory="latch")
    with pytest.raises(ConfigError, match="direction"):
        make_quantizer({"direction": "abs"})
    with pytest.raises(ConfigError, match="bogus"):
        make_quantizer({"rho": 0.9, "bogus": 1})
    with pytest.raises(ConfigError, match="kind"):
        make_quantizer({"kind": "mystery"})
    with pytest.raises(ConfigError, match="step"):
        UniformQuantizer(step=0.0)
    assert issubclass(ConfigError, ValueError)


@pytest.mark.parametrize("factory", [HysteresisQuantizer, LogarithmicQuantizer, UniformQuantizer])
def test_nan_input_raises(factory):
    Q = factory()
    with pytest.raises(ValueError):
        Q(float("nan"))
    with pytest.raises(ValueError):
        Q(float("inf"))


def test_nan_batch_raises_hysteresis():
    Q = HysteresisQuantizer()
    with pytest.raises(ValueError):
        Q.batch(np.array([1.0, float("nan")]), Q.init_batch(2))


# --- 8. make_quantizer -------------------------------------------------------------------------
def test_make_quantizer_kinds():
    ident = make_quantizer(None)
    assert isinstance(ident, IdentityQuantizer)
    assert ident(3.21) == 3.21 and ident(-1e-9) == -1e-9
    assert isinstance(make_quantizer("none"), IdentityQuantizer)
    assert isinstance(make_quantizer({"kind": "none"}), IdentityQuantizer)
    h = make_quantizer({"rho": 0.96, "u_min": 0.99})
    assert isinstance(h, HysteresisQuantizer)
    assert (h.rho, h.u_min, h.direction, h.memory) == (0.96, 0.99, "signed", "table")
    h2 = make_quantizer({"kind": "hysteresis", "rho": 0.5, "direction": "magnitude", "memory": "relay"})
    assert isinstance(h2, HysteresisQuantizer) and h2.memory == "relay"
    lg = make_quantizer({"kind": "logarithmic", "rho": 0.9, "u_min": 0.5})
    assert isinstance(lg, LogarithmicQuantizer) and lg.rho == 0.9
    assert isinstance(make_quantizer("logarithmic"), LogarithmicQuantizer)
    un = make_quantizer({"kind": "uniform", "step": 0.25})
    assert isinstance(un, UniformQuantizer) and un.step == 0.25
    assert make_quantizer(h) is h
    # round trip through to_config
    for q in (h, h2, lg, un):
        assert type(make_quantizer(q.to_config())) is type(q)
        assert make_quantizer(q.to_config()).to_config() == q.to_config()
    with pytest.raises(ConfigError):
        make_quantizer({"kind": "none", "rho": 0.9})


# --- 9. logarithmic sector property ----------------------------------------------------------------
@SETTINGS
@given(us=st.lists(_value, min_size=1, max_size=30), pair=st.sampled_from(RHO_UMIN))
def test_logarithmic_sector(pair, us):
    rho, u_min = pair
    L = LogarithmicQuantizer(rho=rho, u_min=u_min)
    k = L.kappa
    for u in us:
        q = L(u)
        if abs(u) <= u_min / (1 + k):
            assert q == 0.0
        else:
            assert abs(q - u) <= k * abs(u) * (1 + 1e-12), (u, q)
            assert _levels_ok(q, rho, u_min, 0.0)
            assert math.copysign(1.0, q) == math.copysign(1.0, u)
