"""Input quantizers: the hysteresis quantizer (12) of the paper and memoryless ablations.

Hysteresis quantizer (12) (Zhou, Wen, Yang, IEEE TAC 2014), u_i = rho^(1-i) u_min,
kappa = (1 - rho)/(1 + rho). Levels {0, +-u_i, +-u_i (1 + kappa)}::

    Q(u) = u_i sgn(u)            u_i/(1+k) < |u| <= u_i,       u' < 0
                                 u_i       < |u| <= u_i/(1-k), u' > 0
           u_i (1+k) sgn(u)      u_i       < |u| <= u_i/(1-k), u' < 0
                                 u_i/(1-k) < |u| <= u_{i+1},   u' > 0
           0                     |u| <  u_min/(1+k),            u' < 0
                                 u_min/(1+k) <= |u| <= u_min,   u' > 0
           Q(u(t^-))             otherwise (hold)

How this module reads it (NOTES.md "Readings to settle"):

* **sampled time** (a): the quantizer is called once per control sample; u' is the sign of
  u_k - u_{k-1}, with u_{-1} = 0 after :meth:`reset`. u' = 0 holds the previous output.
* **direction** (b): ``direction="signed"`` (default, *as printed*) conditions on u' itself,
  so for u < 0 the loops run the other way round from u > 0. ``direction="magnitude"``
  is the odd-symmetric reading, conditioning on d|u|/dt (Q(-u) = -Q(u) on mirrored paths).
* **dead zone** (c): the hold row also covers |u| < u_min/(1+k) with u' > 0. In continuous
  time Q is 0 throughout that region (every continuous path into it crosses a row that
  outputs 0). In sampled time u can jump into it from far outside, and holding the old level
  there would break Lemma 7 (e.g. u: -5 -> +0.5 holding Q = -5). We output 0 there, which is
  the continuous-time value, so Lemma 7 holds for every sample.
* **memory**: ``memory="table"`` (default, *as printed*) applies the rows literally; the
  output depends only on |u| and the current direction, so on every reversal of direction
  inside an interval the output moves between the interval's two levels. ``memory="relay"``
  is the hysteresis loop drawn in Zhou et al.: the output only changes when the input
  leaves the set of |u| where the current level is one of the two rows' values, so small
  oscillations of u do not switch it. Both satisfy Lemma 7.

Lemma 7: Q(u) = Gamma u + K with 1-kappa <= Gamma <= 1+kappa and |K| <= u_min, for every
sample under every option (tested with hypothesis).

Internally a level is an integer code: 0 -> 0, 2i-1 -> u_i, 2i -> u_i (1+kappa). The
thresholds t_0 = u_min/(1+k) < t_1 = u_1 < t_2 = u_1/(1-k) < t_3 = u_2 < ... cut
[t_0, inf) into intervals j = 0, 1, 2, ...; on interval j the "rising" row gives code j and
the "falling" row code j+1.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Mapping
from typing import Any

import numpy as np

from predef_env.config import (
    _as_float,
    build_from_spec,
    check_choice,
    check_open_interval,
    check_positive,
)

__all__ = [
    "Quantizer",
    "HysteresisQuantizer",
    "LogarithmicQuantizer",
    "UniformQuantizer",
    "IdentityQuantizer",
    "make_quantizer",
]


class _LevelTable:
    """u_i = u_min rho^(1-i), i = 1, 2, ..., computed once (by numpy) and grown on demand.

    The scalar and the batched paths read the same table, so they give bit-identical levels
    (Python's and numpy's ``**`` can differ in the last bit).
    """

    def __init__(self, u_min: float, rho: float):
        self.u_min, self.rho = u_min, rho
        self.array = np.zeros(1)  # index 0 unused
        self.list: list[float] = [0.0]
        self.ensure(64)

    def ensure(self, i_max: int) -> None:
        if i_max < len(self.list):
            return
        n = max(int(i_max) + 1, 2 * len(self.list))
        with np.errstate(over="ignore"):
            self.array = self.u_min * self.rho ** (1.0 - np.arange(n, dtype=float))
        self.array[0] = 0.0
        self.list = self.array.tolist()

    def __getitem__(self, i: int) -> float:
        if i >= len(self.list):
            self.ensure(i)
        return self.list[i]

    def take(self, i: np.ndarray) -> np.ndarray:
        i = np.asarray(i)
        if i.size and int(i.max()) >= len(self.list):
            self.ensure(int(i.max()))
        return self.array[np.clip(i, 0, None)]


class _ThresholdIndex:
    """count(t_i < a) for sorted thresholds t and a >= 0, exactly, without a binary search.

    The bit pattern (int64) of a float >= 0 is monotone in its value: its top bits ``bits >>
    shift`` cut [0, inf) into buckets. At a shift where no two t_i share a bucket, with
    ``base[b]`` = count(t_i below bucket b), count(t_i < a) = base[b] + (a > t[base[b]]):
    two lookups and a comparison, where ``np.searchsorted`` branches unpredictably.
    """

    MAX_BUCKETS = 1 << 16

    def __init__(self, thr: np.ndarray, shift: int, key0: int, base: np.ndarray):
        self.thr, self.shift, self.key0, self.base = thr, shift, key0, base

    @classmethod
    def build(cls, thr: np.ndarray) -> _ThresholdIndex | None:
        """The index of the finite thresholds (None where no table of MAX_BUCKETS serves)."""
        thr = thr[np.isfinite(thr)]
        if thr.size < 2 or thr[0] <= 0.0:
            return None
        bits = thr.view(np.int64)
        for shift in range(48, 20, -2):  # coarsest buckets that separate all thresholds
            keys = bits >> shift
            size = int(keys[-1] - keys[0]) + 1
            if size > cls.MAX_BUCKETS:
                return None
            if np.all(keys[1:] > keys[:-1]):
                key0 = int(keys[0])
                base = np.searchsorted(keys, key0 + np.arange(size), side="left")
                return cls(thr, shift, key0, base)
        return None

    def count(self, a: np.ndarray) -> np.ndarray:
        """count(t_i < a) for a (n,) >= 0 (not NaN); int64 (n,)."""
        b = a.view(np.int64) >> self.shift
        b -= self.key0
        c = self.base.take(b, mode="clip")  # buckets below the first and above the last
        c += a > self.thr.take(c)
        return c


class Quantizer:
    """A stateful map from the controller's u to the applied Q(u), called once per sample.

    ``q = quantizer(u)`` for a float; :meth:`batch` for arrays (the vector environment keeps
    one state per environment). ``switches`` counts output changes since :meth:`reset`.
    """

    kappa: float = 0.0
    u_min: float = 0.0
    has_levels: bool = True  # False: no levels, so no switches are counted

    def reset(self) -> None:
        self.switches = 0
        self._q = 0.0

    @property
    def output(self) -> float:
        """The held output Q(u_{k-1}) (0 after reset)."""
        return self._q

    def __call__(self, u: float) -> float:
        raise NotImplementedError

    # Batched form: state is a dict of arrays, created by init_batch.
    def init_batch(self, n: int) -> dict[str, np.ndarray]:
        return {"q": np.zeros(n), "u": np.zeros(n), "code": np.zeros(n, dtype=np.int64)}

    def batch(self, u: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        """Quantize u (n,), updating ``state`` in place; returns Q(u) (n,)."""
        raise NotImplementedError

    def to_config(self) -> dict[str, Any] | None:
        raise NotImplementedError


class IdentityQuantizer(Quantizer):
    """No quantization: Q(u) = u. It has no levels, so ``switches`` stays 0."""

    has_levels = False

    def __init__(self) -> None:
        self.reset()

    def __call__(self, u: float) -> float:
        u = float(u)
        self._q = u
        return u

    def batch(self, u, state):
        state["q"] = np.asarray(u, dtype=float).copy()
        return state["q"]

    def to_config(self):
        return None


class HysteresisQuantizer(Quantizer):
    """The hysteresis quantizer (12).

    Args:
        rho: quantization density, 0 < rho < 1 (paper: 0.96).
        u_min: size of the dead zone, > 0 (paper: 0.99), in the units of u.
        direction: ``"signed"`` (printed, u') or ``"magnitude"`` (odd-symmetric, d|u|/dt).
        memory: ``"table"`` (printed rows) or ``"relay"`` (hysteresis loop).
    """

    def __init__(self, rho: float = 0.96, u_min: float = 0.99, direction: str = "signed",
                 memory: str = "table"):
        self.rho = check_open_interval("quantizer.rho", rho, 0.0, 1.0)
        self.u_min = check_positive("quantizer.u_min", u_min)
        self.direction = check_choice("quantizer.direction", direction, ("signed", "magnitude"))
        self.memory = check_choice("quantizer.memory", memory, ("table", "relay"))
        self.kappa = (1.0 - self.rho) / (1.0 + self.rho)
        self._t0 = self.u_min / (1.0 + self.kappa)
        self._u_i = _LevelTable(self.u_min, self.rho)
        self._grow_thresholds(32)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self._u = 0.0  # u_{-1} = 0
        self._code = 0

    # --- levels -------------------------------------------------------------------------
    def level(self, code: int) -> float:
        """Magnitude of level ``code``: 0, u_i (code 2i-1) or u_i (1+kappa) (code 2i)."""
        if code <= 0:
            return 0.0
        u_i = self._u_i[(code + 1) // 2]
        return u_i if code % 2 else u_i * (1.0 + self.kappa)

    def levels(self, n: int) -> np.ndarray:
        """The first n positive levels in increasing order (u_1, u_1(1+k), u_2, ...)."""
        return np.array([self.level(k) for k in range(1, n + 1)])

    def _grow_thresholds(self, n: int) -> None:
        """Thresholds t_0..t_2n: t_0 = u_min/(1+k), t_{2i-1} = u_i, t_{2i} = u_{i+1}/(1+k)."""
        self._u_i.ensure(n + 1)
        u = self._u_i.array
        thr = np.empty(2 * n + 1)
        thr[0] = self._t0
        thr[1::2] = u[1:n + 1]
        with np.errstate(invalid="ignore"):
            thr[2::2] = u[2:n + 2] / (1.0 + self.kappa)
        self._thr, self._thr_list, self._n_thr = thr, thr.tolist(), n
        # The batch path's tables: count(t < a) by the float's top bits, and the magnitude of
        # every code the thresholds reach (0..2n+1), computed as level() computes it.
        self._thr_index = _ThresholdIndex.build(thr)
        with np.errstate(over="ignore", invalid="ignore"):
            lev = np.zeros(2 * n + 2)
            lev[1::2] = u[1:n + 2]
            lev[2::2] = u[1:n + 1] * (1.0 + self.kappa)
        self._code_level = lev

    def interval(self, a: float) -> int:
        """Interval index j with t_j < a <= t_{j+1} (j = 0 on [t_0, t_1], -1 below t_0)."""
        if a < self._t0:
            return -1
        while a > self._thr_list[-1]:
            self._grow_thresholds(2 * self._n_thr)
        return max(bisect_left(self._thr_list, a) - 1, 0)

    # --- one sample -----------------------------------------------------------------------
    def __call__(self, u: float) -> float:
        u = float(u)
        if not math.isfinite(u):
            raise ValueError(f"quantizer input u must be finite, got {u!r}")
        a = abs(u)
        if self.direction == "signed":
            du = u - self._u
        elif u * self._u < 0.0:
            du = a  # |u| went through 0 and back up (continuous-time equivalent of a sign jump)
        else:
            du = a - abs(self._u)
        j = self.interval(a)
        code = self._code
        if j < 0:
            code = 0  # dead zone: 0 for both directions (see module docstring, reading c)
        elif du != 0.0:
            same_side = code == 0 or (u > 0) == (self._q > 0)
            if not (self.memory == "relay" and same_side and j <= code <= j + 1):
                code = j if du > 0 else j + 1
        # du == 0: u (signed) or |u| with the same sign (magnitude) repeats: hold the level.
        q = math.copysign(self.level(code), u) if code else 0.0
        if q != self._q:
            self.switches += 1
        self._u, self._code, self._q = u, code, q
        return q

    # --- batched --------------------------------------------------------------------------
    def interval_batch(self, a: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`interval` (the same threshold table, so identical results)."""
        a = np.asarray(a, dtype=float)
        if a.size:
            while a.max() > self._thr[-1]:
                self._grow_thresholds(2 * self._n_thr)
        return self._interval_batch(a)

    def _interval_batch(self, a: np.ndarray) -> np.ndarray:
        """:meth:`interval_batch` for a within the thresholds. With c = count(t_i < a)
        (searchsorted "left"), max(c - 1, 0) from t_0 on and -1 below t_0 is c - (a != t_0)."""
        index = self._thr_index
        count = (np.searchsorted(self._thr, a, side="left") if index is None
                 else index.count(a))
        count -= a != self._t0
        return count

    def level_batch(self, code: np.ndarray) -> np.ndarray:
        code = np.asarray(code)
        u_i = self._u_i.take((code + 1) // 2)
        lev = np.where(code % 2 == 1, u_i, u_i * (1.0 + self.kappa))
        return np.where(code <= 0, 0.0, lev)

    def batch(self, u, state):
        u = np.asarray(u, dtype=float)
        a = np.abs(u)
        if a.size:
            top = a.max()  # NaN if any u is NaN
            if not math.isfinite(top):
                raise ValueError("quantizer input u must be finite")
            while top > self._thr[-1]:
                self._grow_thresholds(2 * self._n_thr)
        u_prev, code = state["u"], state["code"]
        if self.direction == "signed":
            du = u - u_prev
        else:  # a sign jump counts as |u| rising from 0, as in the scalar form
            du = np.where(u * u_prev < 0.0, a, a - np.abs(u_prev))
        j = self._interval_batch(a)
        keep = du == 0.0
        if self.memory == "relay":
            same_side = (code == 0) | ((u > 0) == (state["q"] > 0))
            keep |= same_side & (j <= code) & (code <= j + 1)
        new = j + (du < 0)  # rising: j, falling: j + 1 (du == 0 keeps the code)
        code = np.where(keep, code, new)
        code[j < 0] = 0
        # level(code) from the table; + 0.0: copysign's -0.0 at code 0 is the scalar form's 0.0
        q = np.copysign(self._code_level.take(code), u)
        q += 0.0
        state["u"], state["code"], state["q"] = u, code, q
        return q

    def to_config(self):
        return {"kind": "hysteresis", "rho": self.rho, "u_min": self.u_min,
                "direction": self.direction, "memory": self.memory}


class LogarithmicQuantizer(Quantizer):
    """Memoryless logarithmic quantizer (ablation), levels {0, +-u_i}, u_i = rho^(1-i) u_min.

    Q(u) = u_i sgn(u) for u_i/(1+k) < |u| <= u_i/(1-k); 0 for |u| <= u_min/(1+k).
    Sector bound: Q = (1 + D) u with |D| <= kappa outside the dead zone.
    """

    def __init__(self, rho: float = 0.96, u_min: float = 0.99):
        self.rho = check_open_interval("quantizer.rho", rho, 0.0, 1.0)
        self.u_min = check_positive("quantizer.u_min", u_min)
        self.kappa = (1.0 - self.rho) / (1.0 + self.rho)
        self._u_i = _LevelTable(self.u_min, self.rho)
        self._grow_thresholds(32)
        self.reset()

    def _grow_thresholds(self, n: int) -> None:
        """s_k = u_{k+1}/(1+k), k = 0..n-1; u_i/(1-kappa) = u_{i+1}/(1+kappa) = s_i."""
        self._u_i.ensure(n + 1)
        with np.errstate(invalid="ignore"):
            self._thr = self._u_i.array[1:n + 1] / (1.0 + self.kappa)
        self._thr_list, self._n_thr = self._thr.tolist(), n

    def _magnitude(self, a: float) -> float:
        # s_{i-1} < a <= s_i gives u_i (s_0 below the first level means the dead zone, 0).
        while a > self._thr_list[-1]:
            self._grow_thresholds(2 * self._n_thr)
        return self._u_i[bisect_left(self._thr_list, a)]

    def __call__(self, u: float) -> float:
        u = float(u)
        if not math.isfinite(u):
            raise ValueError(f"quantizer input u must be finite, got {u!r}")
        q = math.copysign(self._magnitude(abs(u)), u) if u else 0.0
        if q != self._q:
            self.switches += 1
        self._q = q
        return q

    def batch(self, u, state):
        u = np.asarray(u, dtype=float)
        a = np.abs(u)
        if a.size:
            while a.max() > self._thr[-1]:
                self._grow_thresholds(2 * self._n_thr)
        u_i = self._u_i.take(np.searchsorted(self._thr, a, side="left"))
        q = np.where(a <= self.u_min / (1.0 + self.kappa), 0.0, np.copysign(u_i, u))
        state["q"] = q
        return q

    def to_config(self):
        return {"kind": "logarithmic", "rho": self.rho, "u_min": self.u_min}


class UniformQuantizer(Quantizer):
    """Memoryless uniform (mid-tread) quantizer: Q(u) = step * round(u / step)."""

    def __init__(self, step: float = 1.0):
        self.step = check_positive("quantizer.step", step)
        self.u_min = self.step / 2.0  # |Q(u) - u| <= step/2: Lemma 7 with Gamma = 1
        self.reset()

    def __call__(self, u: float) -> float:
        u = float(u)
        if not math.isfinite(u):
            raise ValueError(f"quantizer input u must be finite, got {u!r}")
        q = self.step * round(u / self.step)
        if q != self._q:
            self.switches += 1
        self._q = q
        return q

    def batch(self, u, state):
        state["q"] = self.step * np.round(np.asarray(u, dtype=float) / self.step)
        return state["q"]

    def to_config(self):
        return {"kind": "uniform", "step": self.step}


_KINDS = {
    "hysteresis": HysteresisQuantizer,
    "logarithmic": LogarithmicQuantizer,
    "uniform": UniformQuantizer,
}


def make_quantizer(spec: Mapping[str, Any] | Quantizer | str | None) -> Quantizer:
    """Build a quantizer: ``None`` (no quantization), a name, or ``{"kind": ..., **params}``.

    Args:
        spec: None, a kind name, or a dict; a dict without ``kind`` is the hysteresis
            quantizer, e.g. ``{"rho": 0.96, "u_min": 0.99}``; a quantizer is returned as it is.

    Returns:
        The quantizer (:class:`IdentityQuantizer` for None).

    Raises:
        ConfigError: an unknown kind or key, or a parameter out of range.
    """
    if spec is None or spec in ("none", "identity") or (
            isinstance(spec, Mapping) and spec.get("kind") in ("none", "identity") and len(spec) == 1):
        return IdentityQuantizer()
    if isinstance(spec, Mapping):  # numeric parameters may arrive as strings from YAML ("1e-3")
        spec = {k: (v if k in ("kind", "direction", "memory") else _as_float(f"quantizer.{k}", v))
                for k, v in spec.items()}
    return build_from_spec("quantizer", spec, _KINDS, "hysteresis", Quantizer)
