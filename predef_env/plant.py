"""Strict-feedback plants: the paper's system (11) and its electromechanical example (Section 4).

System (11), order m::

    x_s' = x_{s+1} + g_s(x_1..x_s)    (s = 1..m-1)
    x_m' = Q(u)    + g_m(x_1..x_m),     y = x_1

:class:`StrictFeedbackPlant` is this system for any user-supplied g (vectorised over a batch
of states). Its right-hand side is split as ``x' = A x + b q + n(x)`` with a constant matrix
A (the chain of integrators plus any linear part of g the plant declares) and a nonlinear
remainder n(x). The integrator in :mod:`predef_env.dynamics` treats ``A x + b q`` exactly and
n(x) with fourth-order Runge-Kutta, so a stiff linear part (the dawson1994 preset's
electrical pole near -200 1/s) costs no sub-steps.

:class:`ElectromechanicalPlant` is the example of Section 4 (Dawson, Carroll, Schneider
1994, a brush DC motor turning a link with a load)::

    M q'' + B q' + N sin q = I,     L I' = v0 - R I - K_B q'
    x1 = q, x2 = q', x3 = I/M, u = v0/(M L):
    x1' = x2
    x2' = x3 - (N/M) sin x1 - (B/M) x2
    x3' = Q(u) - K_B/(M L) x2 - c_R x3

Two named presets (Table 1 and NOTES.md "What the printed example leaves open"):

================  ======================================  =====================================
parameter         ``"paper"`` (as printed)                ``"dawson1994"`` (physically consistent)
================  ======================================  =====================================
N                 m L0 G/(2 Kt) + M0 G/Kt                  m L0 G/(2 Kt) + M0 L0 G/Kt
L                 6 H                                     25 mH
c_R (x3' term)    R/(M L)                                 R/L
================  ======================================  =====================================

Units: SI throughout (rad, rad/s, A, V, H, Ohm, kg, m). x3 = I/M is in A / (kg m^2 / (N m/A))
= rad/s^2; u = v0/(M L) is in rad/s^3.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from predef_env.config import ConfigError, _as_float, check_choice, check_positive, reject_unknown

__all__ = [
    "ElectromechParams",
    "PRESETS",
    "RANDOMIZED_PARAMS",
    "electromech_linear_part",
    "StrictFeedbackPlant",
    "ElectromechanicalPlant",
    "make_plant",
]


@dataclasses.dataclass(frozen=True)
class ElectromechParams:
    """Physical parameters of the link-motor-load system (Table 1), SI units.

    ``n_form`` and ``x3_resistance`` select between the printed equations and the
    physically consistent ones (see the module docstring).
    """

    G: float = 9.8  # gravity, m/s^2
    J: float = 1.625e-3  # rotor inertia, kg m^2
    m: float = 0.506  # link mass, kg
    B0: float = 16.25e-3  # viscous friction at the joint, N m s/rad
    R: float = 5.0  # armature resistance, Ohm
    L: float = 6.0  # armature inductance, H (as printed; 25e-3 in Dawson et al.)
    R0: float = 0.023  # load radius, m
    M0: float = 0.434  # load mass, kg
    L0: float = 0.305  # link length, m
    K_B: float = 0.9  # back-emf coefficient, V s/rad
    Kt: float = 0.9  # torque constant (electromechanical conversion), N m/A
    n_form: str = "printed"  # "printed": M0 G/Kt; "consistent": M0 L0 G/Kt
    x3_resistance: str = "printed"  # "printed": R/(M L) x3; "consistent": R/L x3

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.type in ("float", float):
                object.__setattr__(self, f.name, check_positive(f"plant.{f.name}",
                                                                getattr(self, f.name)))
        check_choice("plant.n_form", self.n_form, ("printed", "consistent"))
        check_choice("plant.x3_resistance", self.x3_resistance, ("printed", "consistent"))

    # Derived quantities of Section 4.
    @property
    def M(self) -> float:
        """Inertia term M = J/Kt + m L0^2/(3 Kt) + M0 L0^2/Kt + 2 M0 R0^2/(5 Kt)."""
        return (self.J / self.Kt + self.m * self.L0**2 / (3 * self.Kt)
                + self.M0 * self.L0**2 / self.Kt + 2 * self.M0 * self.R0**2 / (5 * self.Kt))

    @property
    def N(self) -> float:
        """Gravity term N; the printed form drops L0 from the load's torque arm."""
        load_arm = 1.0 if self.n_form == "printed" else self.L0
        return self.m * self.L0 * self.G / (2 * self.Kt) + self.M0 * load_arm * self.G / self.Kt

    @property
    def B(self) -> float:
        """Damping B = B0/Kt."""
        return self.B0 / self.Kt

    @property
    def c_R(self) -> float:
        """Coefficient of x3 in x3': R/(M L) as printed, R/L when consistent (1/s)."""
        return self.R / (self.M * self.L) if self.x3_resistance == "printed" else self.R / self.L

    def replace(self, **overrides: Any) -> ElectromechParams:
        reject_unknown("plant", overrides, [f.name for f in dataclasses.fields(self)])
        return dataclasses.replace(self, **overrides)

    def scaled(self, factors: np.ndarray) -> ElectromechParams:
        """Parameters with each of :data:`RANDOMIZED_PARAMS` times its factor.

        ``factors`` (len(RANDOMIZED_PARAMS),) > 0, in the order of :data:`RANDOMIZED_PARAMS`:
        one parameter set (validated). ``factors`` (n, len(RANDOMIZED_PARAMS)): a batch of n
        sets whose randomised fields are (n,) arrays (the others stay floats), so ``M``,
        ``N``, ``B`` and ``c_R`` are (n,) arrays, row i the same numbers as
        ``scaled(factors[i])``; not validated again (positive factors keep fields positive).
        """
        factors = np.asarray(factors, dtype=float)
        if factors.ndim == 1:
            return self.replace(**{name: getattr(self, name) * float(c)
                                   for name, c in zip(RANDOMIZED_PARAMS, factors)})
        out = object.__new__(ElectromechParams)
        for f in dataclasses.fields(self):
            object.__setattr__(out, f.name, getattr(self, f.name))
        for j, name in enumerate(RANDOMIZED_PARAMS):
            object.__setattr__(out, name, getattr(self, name) * factors[:, j])
        return out


# The parameters that ``param_randomization`` scales, each by its own factor U(1-f, 1+f),
# drawn in this order (G, n_form and x3_resistance stay).
RANDOMIZED_PARAMS = ("J", "m", "B0", "R", "L", "R0", "M0", "L0", "K_B", "Kt")


def electromech_linear_part(params: ElectromechParams) -> np.ndarray:
    """The linear part of g (B/M, K_B/(M L) and c_R terms): (3, 3), or (n, 3, 3) for a batch.

    ``params`` may hold (n,) arrays (:meth:`ElectromechParams.scaled`).
    """
    M, L = params.M, params.L
    shape = np.shape(M)
    out = np.zeros(shape + (3, 3))
    out[..., 1, 1] = -params.B / M
    out[..., 2, 1] = -params.K_B / (M * L)
    out[..., 2, 2] = -params.c_R
    return out


PRESETS: dict[str, ElectromechParams] = {
    "paper": ElectromechParams(),
    "dawson1994": ElectromechParams(L=25e-3, n_form="consistent", x3_resistance="consistent"),
}


class StrictFeedbackPlant:
    """System (11) of order m with user-supplied nonlinearities.

    Args:
        g: callable ``g(x) -> array`` with ``x`` of shape (..., m) returning (..., m): the
            g_s(x_1..x_s) stacked (g_s must depend on x_1..x_s only; the class does not check).
        order: m >= 1.
        linear: optional (m, m) matrix of a linear part of g that the integrator should treat
            exactly (``g(x)`` must then return only the remainder). Default: none.
        stiffness: optional estimate (1/s) of the fastest rate of the *remainder* g; sets the
            automatic number of integrator sub-steps. Default 10 1/s.

    The right-hand side is ``x' = A x + b q + n(x)`` with ``A = shift + linear``, ``b = e_m``.
    """

    def __init__(self, g: Callable[[np.ndarray], np.ndarray], order: int,
                 linear: np.ndarray | None = None, stiffness: float = 10.0):
        if int(order) != order or order < 1:
            raise ConfigError(f"plant order must be an integer >= 1, got {order!r}")
        self.order = m = int(order)
        self._g = g
        A = np.diag(np.ones(m - 1), k=1)  # the chain x_s' = x_{s+1}
        if linear is not None:
            linear = np.asarray(linear, dtype=float)
            if linear.shape != (m, m):
                raise ConfigError(f"plant linear part must have shape ({m}, {m}), got {linear.shape}")
            A = A + linear
        self.A = A
        self.b = np.zeros(m)
        self.b[-1] = 1.0
        self.stiffness = check_positive("plant.stiffness", stiffness)

    def nonlinear(self, x: np.ndarray) -> np.ndarray:
        """n(x): the part of the right-hand side not in ``A x + b q``; shape like x."""
        return self._g(x)

    def rhs(self, x: np.ndarray, q: np.ndarray | float) -> np.ndarray:
        """x' for states x (..., m) and applied input q = Q(u) (...,)."""
        x = np.asarray(x, dtype=float)
        return x @ self.A.T + np.multiply.outer(np.asarray(q, dtype=float), self.b) + self.nonlinear(x)

    def g(self, x: np.ndarray) -> np.ndarray:
        """The g_s of (11) stacked: rhs(x, 0) minus the chain x_{s+1}."""
        x = np.asarray(x, dtype=float)
        chain = np.zeros_like(x)
        chain[..., :-1] = x[..., 1:]
        return self.rhs(x, 0.0) - chain

    def describe(self) -> dict[str, Any]:
        return {"kind": "strict_feedback", "order": self.order}


class ElectromechanicalPlant(StrictFeedbackPlant):
    """The electromechanical example of Section 4 (order 3) for given parameters.

    g_1 = 0, g_2 = -(N/M) sin x1 - (B/M) x2, g_3 = -K_B/(M L) x2 - c_R x3. The linear terms
    go into A (treated exactly); only -(N/M) sin x1 is the integrator's nonlinear remainder.
    """

    def __init__(self, params: ElectromechParams, preset: str | None = None):
        self.params = params
        self.preset = preset
        M = params.M
        self.n_over_m = params.N / M
        linear = electromech_linear_part(params)
        # The remainder's fastest rate is the small-angle pendulum frequency sqrt(N/M).
        super().__init__(self._sin_term, order=3, linear=linear,
                         stiffness=math.sqrt(self.n_over_m))

    def _sin_term(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros_like(x)
        out[..., 1] = -self.n_over_m * np.sin(x[..., 0])
        return out

    def u_from_voltage(self, v0: float) -> float:
        """u = v0 / (M L) (rad/s^3) for an armature voltage v0 (V)."""
        return v0 / (self.params.M * self.params.L)

    def voltage_from_u(self, u: float) -> float:
        """v0 = u M L (V)."""
        return u * self.params.M * self.params.L

    def describe(self) -> dict[str, Any]:
        p = self.params
        return {"kind": "electromechanical", "preset": self.preset, "M": p.M, "N": p.N, "B": p.B,
                "N_over_M": p.N / p.M, "B_over_M": p.B / p.M, "KB_over_ML": p.K_B / (p.M * p.L),
                "c_R": p.c_R, **dataclasses.asdict(p)}


def make_plant(spec: str | Mapping[str, Any] | StrictFeedbackPlant | None = "paper") -> StrictFeedbackPlant:
    """Build a plant from a preset name, a dict of overrides, or pass a plant through.

    Args:
        spec: ``"paper"`` / ``"dawson1994"``; a dict ``{"preset": "dawson1994", "L": 0.03, ...}``
            starts from the preset (default ``"paper"``) and overrides any
            :class:`ElectromechParams` field; a plant is returned as it is.

    Returns:
        The plant.

    Raises:
        ConfigError: an unknown preset or field, or a parameter out of range.
    """
    if spec is None:
        spec = "paper"
    if isinstance(spec, StrictFeedbackPlant):
        return spec
    if isinstance(spec, str):
        spec = {"preset": spec}
    if not isinstance(spec, Mapping):
        raise ConfigError(f"plant must be a preset name, a mapping or a plant, got {spec!r}")
    spec = dict(spec)
    preset = spec.pop("preset", "paper")
    if preset not in PRESETS:
        raise ConfigError(f"plant preset must be one of {sorted(PRESETS)}, got {preset!r}")
    params = PRESETS[preset].replace(**{k: (_as_float(f"plant.{k}", v) if k not in
                                            ("n_form", "x3_resistance") else v)
                                        for k, v in spec.items()})
    return ElectromechanicalPlant(params, preset=preset)
