"""Reference trajectories y_r(t) with exact derivatives.

The controller of Zhang & Yu needs y_r, y_r', ..., y_r^(m) (the network inputs X_s contain
them). Every reference here returns them exactly (closed form), for a scalar time or an
array of times:

    ref.derivatives(t, order)  ->  array of shape (order + 1,) + shape(t)

Units: t in s, y_r in rad, y_r^(k) in rad/s^k.

References with randomness (:class:`RandomSmoothReference`) redraw their parameters in
:meth:`Reference.reset` from the generator the environment passes (``env.np_random``), so
they are reproducible under the environment's seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.polynomial import polynomial as P

from predef_env.config import (
    ConfigError,
    _as_float,
    build_from_spec,
    check_nonnegative,
    check_positive,
)

__all__ = [
    "Reference",
    "SineReference",
    "MultiSineReference",
    "SmoothStepReference",
    "RandomSmoothReference",
    "SwitchedReference",
    "sine_sum",
    "make_reference",
]


class Reference:
    """Base class: a smooth scalar signal with closed-form derivatives."""

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Redraw random parameters (no-op for deterministic references)."""

    def derivatives(self, t: float | np.ndarray, order: int) -> np.ndarray:
        """y_r and its first ``order`` time derivatives at ``t``: shape (order+1,)+shape(t)."""
        raise NotImplementedError

    def derivatives_list(self, t: float, order: int) -> list[float]:
        """:meth:`derivatives` at one time as a list of floats (fast path of the single env)."""
        return self.derivatives(float(t), order).tolist()

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        return self.derivatives(t, 0)[0]

    def bound(self, order: int) -> float:
        """An upper bound on sup_t |y_r^(k)| for k <= order (used for observation scaling)."""
        raise NotImplementedError

    def to_config(self) -> dict[str, Any]:
        raise NotImplementedError


def sine_sum(t, amplitudes, omegas, phases, offset, order):
    """Sum_i A_i sin(w_i t + phi_i) + offset and its derivatives, closed form.

    Returns (order + 1,) + shape(t); the i-th amplitude, omega and phase may be arrays that
    broadcast against t.
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros((order + 1,) + t.shape)
    for a, w, ph in zip(amplitudes, omegas, phases):
        arg = w * t + ph
        s, c = np.sin(arg), np.cos(arg)
        for k in range(order + 1):
            # d^k/dt^k sin(arg) = w^k sin(arg + k pi/2): cycle sin, cos, -sin, -cos.
            base = (s, c, -s, -c)[k % 4]
            out[k] += a * w**k * base
    out[0] += offset
    return out


class SineReference(Reference):
    """y_r = amplitude * sin(omega t + phase) + offset (the paper's y_r = sin t by default)."""

    def __init__(self, amplitude: float = 1.0, omega: float = 1.0, phase: float = 0.0,
                 offset: float = 0.0):
        self.amplitude = _as_float("reference.amplitude", amplitude)
        self.omega = check_nonnegative("reference.omega", omega)
        self.phase = _as_float("reference.phase", phase)
        self.offset = _as_float("reference.offset", offset)

    def derivatives(self, t, order):
        return sine_sum(t, (self.amplitude,), (self.omega,), (self.phase,), self.offset, order)

    def derivatives_list(self, t, order):
        arg = self.omega * t + self.phase
        s, c = math.sin(arg), math.cos(arg)
        cycle = (s, c, -s, -c)
        a, w = self.amplitude, self.omega
        out = [a * w**k * cycle[k % 4] for k in range(order + 1)]
        out[0] += self.offset
        return out

    def bound(self, order):
        return abs(self.offset) + abs(self.amplitude) * max(1.0, self.omega) ** order

    def to_config(self):
        return {"kind": "sine", "amplitude": self.amplitude, "omega": self.omega,
                "phase": self.phase, "offset": self.offset}


class MultiSineReference(Reference):
    """y_r = offset + sum_i amplitudes[i] sin(omegas[i] t + phases[i])."""

    def __init__(self, amplitudes: Sequence[float] = (0.7, 0.3), omegas: Sequence[float] = (1.0, 2.5),
                 phases: Sequence[float] | None = None, offset: float = 0.0):
        self.amplitudes = [_as_float("reference.amplitudes", a) for a in amplitudes]
        self.omegas = [check_nonnegative("reference.omegas", w) for w in omegas]
        if len(self.amplitudes) != len(self.omegas) or not self.amplitudes:
            raise ConfigError("reference.amplitudes and reference.omegas must be non-empty and "
                              f"of equal length, got {len(self.amplitudes)} and {len(self.omegas)}")
        phases = [0.0] * len(self.omegas) if phases is None else list(phases)
        if len(phases) != len(self.omegas):
            raise ConfigError("reference.phases must have one entry per component")
        self.phases = [_as_float("reference.phases", p) for p in phases]
        self.offset = _as_float("reference.offset", offset)

    def derivatives(self, t, order):
        return sine_sum(t, self.amplitudes, self.omegas, self.phases, self.offset, order)

    def bound(self, order):
        return abs(self.offset) + sum(abs(a) * max(1.0, w) ** order
                                      for a, w in zip(self.amplitudes, self.omegas))

    def to_config(self):
        return {"kind": "multisine", "amplitudes": list(self.amplitudes),
                "omegas": list(self.omegas), "phases": list(self.phases), "offset": self.offset}


class SmoothStepReference(Reference):
    """y_r = offset + amplitude/2 * (1 + tanh((t - t_step)/width)): a C-infinity step.

    Derivatives use d/dt tanh(s) = (1 - tanh^2 s)/width, so the k-th derivative is a
    polynomial P_k(tanh s) with P_{k+1} = P_k' (1 - T^2) / width, exact for every order.
    """

    def __init__(self, amplitude: float = 1.0, t_step: float = 5.0, width: float = 1.0,
                 offset: float = 0.0):
        self.amplitude = _as_float("reference.amplitude", amplitude)
        self.t_step = _as_float("reference.t_step", t_step)
        self.width = check_positive("reference.width", width)
        self.offset = _as_float("reference.offset", offset)
        self._polys: list[np.ndarray] = [np.array([0.0, 1.0])]  # P_0(T) = T

    def _poly(self, k):
        one_minus_t2 = np.array([1.0, 0.0, -1.0])
        while len(self._polys) <= k:
            prev = self._polys[-1]
            self._polys.append(P.polymul(P.polyder(prev), one_minus_t2) / self.width)
        return self._polys[k]

    def derivatives(self, t, order):
        t = np.asarray(t, dtype=float)
        th = np.tanh((t - self.t_step) / self.width)
        out = np.empty((order + 1,) + t.shape)
        for k in range(order + 1):
            out[k] = 0.5 * self.amplitude * P.polyval(th, self._poly(k))
        out[0] += 0.5 * self.amplitude + self.offset
        return out

    def bound(self, order):
        grid = np.linspace(-1.0, 1.0, 401)
        m = max(np.max(np.abs(P.polyval(grid, self._poly(k)))) for k in range(order + 1))
        return abs(self.offset) + abs(self.amplitude) * max(1.0, m)

    def to_config(self):
        return {"kind": "step", "amplitude": self.amplitude, "t_step": self.t_step,
                "width": self.width, "offset": self.offset}


class RandomSmoothReference(Reference):
    """A random band-limited signal: a multi-sine redrawn from the env RNG on every reset.

    ``n_components`` frequencies are drawn uniformly in [omega_min, omega_max] rad/s, phases
    uniformly in [0, 2 pi), and amplitudes from a Dirichlet(1..1) split of ``amplitude``, so
    that |y_r| <= amplitude always and |y_r^(k)| <= amplitude * omega_max^k.
    """

    def __init__(self, amplitude: float = 1.0, n_components: int = 3, omega_min: float = 0.2,
                 omega_max: float = 2.0):
        self.amplitude = check_positive("reference.amplitude", amplitude)
        if int(n_components) != n_components or n_components < 1:
            raise ConfigError(f"reference.n_components must be an integer >= 1, got {n_components!r}")
        self.n_components = int(n_components)
        self.omega_min = check_positive("reference.omega_min", omega_min)
        self.omega_max = check_positive("reference.omega_max", omega_max)
        if self.omega_max < self.omega_min:
            raise ConfigError("reference.omega_max must be >= reference.omega_min")
        self._current = MultiSineReference([self.amplitude], [self.omega_min])
        self.reset(np.random.default_rng(0))

    def draw(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One episode's (amplitudes, omegas, phases), each (n_components,), from ``rng``.

        Draws omegas, then phases, then the Dirichlet split (the order :meth:`reset` uses);
        the vector env calls it with each sub-environment's generator.
        """
        w = rng.uniform(self.omega_min, self.omega_max, self.n_components)
        ph = rng.uniform(0.0, 2.0 * math.pi, self.n_components)
        a = self.amplitude * rng.dirichlet(np.ones(self.n_components))
        return a, w, ph

    def reset(self, rng=None):
        a, w, ph = self.draw(np.random.default_rng() if rng is None else rng)
        self._current = MultiSineReference(a.tolist(), w.tolist(), ph.tolist())

    def derivatives(self, t, order):
        return self._current.derivatives(t, order)

    def bound(self, order):
        return self.amplitude * max(1.0, self.omega_max) ** order

    def to_config(self):
        return {"kind": "random", "amplitude": self.amplitude, "n_components": self.n_components,
                "omega_min": self.omega_min, "omega_max": self.omega_max}


class SwitchedReference(Reference):
    """A reference drawn on every reset from a switched family (the robust RL task's).

    Each reset picks one of ``kinds`` uniformly, then its parameters, from the env RNG:

    - ``"sine"``: A sin(w t + phi), A ~ U(amplitude), w ~ U(omega), phi ~ U[0, 2 pi);
    - ``"multisine"``: ``n_components`` sines, frequencies ~ U(omega), phases ~ U[0, 2 pi),
      amplitudes a Dirichlet(1..1) split of A ~ U(amplitude);
    - ``"step"``: a smooth step (:class:`SmoothStepReference`) from level a to level b,
      a, b ~ U(-A_max, A_max), at t_step ~ U(t_step), width ~ U(width).

    ``amplitude``, ``omega``, ``t_step`` and ``width`` are (low, high) ranges (rad, rad/s, s,
    s). Every draw satisfies |y_r| <= A_max = amplitude[1], so :meth:`bound` holds for the
    whole family.
    """

    def __init__(self, kinds: Sequence[str] = ("sine", "multisine", "step"),
                 amplitude: Sequence[float] = (0.2, 1.0), omega: Sequence[float] = (0.2, 2.0),
                 n_components: int = 3, t_step: Sequence[float] = (2.0, 30.0),
                 width: Sequence[float] = (0.5, 2.0)):
        kinds = list(kinds)
        if not kinds or any(k not in ("sine", "multisine", "step") for k in kinds):
            raise ConfigError("reference.kinds must be a non-empty list of 'sine', 'multisine', "
                              f"'step', got {kinds!r}")
        self.kinds = kinds
        self.amplitude = _range("reference.amplitude", amplitude, check_positive)
        self.omega = _range("reference.omega", omega, check_positive)
        self.t_step = _range("reference.t_step", t_step, check_nonnegative)
        self.width = _range("reference.width", width, check_positive)
        if int(n_components) != n_components or n_components < 1:
            raise ConfigError(f"reference.n_components must be an integer >= 1, got {n_components!r}")
        self.n_components = int(n_components)
        self.kind = kinds[0]
        self._current: Reference = SineReference(self.amplitude[1], self.omega[0])
        self.reset(np.random.default_rng(0))

    def draw(self, rng: np.random.Generator) -> tuple[str, Reference]:
        """One episode's (kind, reference) from ``rng``: the kind, then its parameters.

        :meth:`reset` uses it; the vector env calls it with each sub-environment's generator
        and evaluates the drawn parameters as arrays (:mod:`predef_env.reference_rows`).
        """
        kind = self.kinds[int(rng.integers(len(self.kinds)))]
        a_lo, a_hi = self.amplitude
        if kind == "sine":
            return kind, SineReference(float(rng.uniform(a_lo, a_hi)),
                                       float(rng.uniform(*self.omega)),
                                       float(rng.uniform(0.0, 2.0 * math.pi)))
        if kind == "multisine":
            n = self.n_components
            w = rng.uniform(*self.omega, n)
            ph = rng.uniform(0.0, 2.0 * math.pi, n)
            a = float(rng.uniform(a_lo, a_hi)) * rng.dirichlet(np.ones(n))
            return kind, MultiSineReference(a.tolist(), w.tolist(), ph.tolist())
        start, end = rng.uniform(-a_hi, a_hi, 2)
        return kind, SmoothStepReference(float(end - start), float(rng.uniform(*self.t_step)),
                                         float(rng.uniform(*self.width)), float(start))

    def reset(self, rng=None):
        self.kind, self._current = self.draw(np.random.default_rng() if rng is None else rng)

    def derivatives(self, t, order):
        return self._current.derivatives(t, order)

    def derivatives_list(self, t, order):
        return self._current.derivatives_list(t, order)

    def bound(self, order):
        # Sines: A_max w_max^k; steps: half the largest jump (A_max) times max |P_k| at the
        # smallest width (SmoothStepReference.bound of a unit step, less its offset part).
        a_hi, w_hi = self.amplitude[1], self.omega[1]
        sines = a_hi * max(1.0, w_hi) ** order
        if "step" not in self.kinds:
            return sines
        step = SmoothStepReference(2.0, 0.0, self.width[0])
        grid = np.linspace(-1.0, 1.0, 401)
        p = max(np.max(np.abs(P.polyval(grid, step._poly(k)))) for k in range(1, order + 1)) \
            if order >= 1 else 0.0
        return float(max(sines, a_hi * max(1.0, p)))

    def to_config(self):
        return {"kind": "switched", "kinds": list(self.kinds), "amplitude": list(self.amplitude),
                "omega": list(self.omega), "n_components": self.n_components,
                "t_step": list(self.t_step), "width": list(self.width)}


def _range(name: str, value: Any, check) -> tuple[float, float]:
    """A (low, high) range with low <= high, each checked by ``check``."""
    if isinstance(value, (int, float)) or len(value) != 2:
        raise ConfigError(f"{name} must be a (low, high) pair, got {value!r}")
    lo, hi = check(name, value[0]), check(name, value[1])
    if hi < lo:
        raise ConfigError(f"{name} must have low <= high, got {value!r}")
    return lo, hi


_KINDS = {
    "sine": SineReference,
    "multisine": MultiSineReference,
    "step": SmoothStepReference,
    "random": RandomSmoothReference,
    "switched": SwitchedReference,
}


def make_reference(spec: str | Mapping[str, Any] | Reference | None = None) -> Reference:
    """Build a reference from a name (``"sine"``), a dict ``{"kind": ..., **params}``, or pass one through.

    Args:
        spec: a kind name, a dict, a reference (returned as it is), or None for the paper's
            y_r = sin t.

    Returns:
        The reference.

    Raises:
        ConfigError: an unknown kind or key, or a parameter out of range.
    """
    if spec is None:
        return SineReference()
    return build_from_spec("reference", spec, _KINDS, "sine", Reference)
