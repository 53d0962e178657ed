"""Design parameters of the paper's controller (:class:`BacksteppingConfig`), read from YAML.

``configs/controller/paper.yaml`` holds the paper's Section 4 values; every key is checked
on load (unknown keys and values outside their range are a
:class:`~predef_env.config.ConfigError` naming the key). The derived constants tau1, tau2
(1/s) and kappa follow Lemma 1 and Lemma 7 (see :mod:`agents.control.backstepping`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.control._common import float_tuple, from_yaml_keys, to_yaml_keys
from agents.control.rbf import RBFGrid
from predef_env.config import (
    ConfigError,
    check_choice,
    check_int,
    check_nonnegative,
    check_open_interval,
    check_positive,
    load_yaml,
)
from predef_env.config import from_dict as _config_from_dict
from predef_env.reference import make_reference

__all__ = ["BacksteppingConfig", "ETA_SCHEMES"]

ETA_SCHEMES = ("semi_implicit", "euler")


@dataclass
class BacksteppingConfig:
    """Design parameters of the controller; defaults are the paper's Section 4 values.

    YAML uses the key ``lambda`` for :attr:`lam` (``lambda`` is a Python keyword); build from a
    mapping with :meth:`from_dict`, which also rejects unknown keys.

    Attributes
    ----------
    m : order of the strict-feedback system (11), m >= 1.
    p : exponent, 0 < p < 0.5 (Lemma 1).
    predefined_time : T_j in s, > 0.
    a, d, lam : per-step design constants a_s, d_s, lambda_s > 0 (length m).
    eta_hat0 : initial estimates eta^_s(0) >= 0 (length m).
    epsilon : accuracy threshold of the switch in (24), (40), (52), > 0.
    rho : quantization density of (12) in (0, 1), or None (no quantizer: kappa = 0).
    rbf : the grid of every network input (centres per input, range, width).
    dt : control period in s, > 0 (used by :meth:`PredefinedTimeBackstepping.predict`).
    reference : spec for :func:`predef_env.reference.make_reference` (None: y_r = sin t).
    x1_includes_eta : if True, X_1 = [x_1, y_r, y_r', eta^_1]; the paper prints it without.
    zeta_m_switch : if True, zeta_m uses the same |chi_m| < epsilon switch as zeta_s; the paper
        prints only the >= branch of (52), so False reproduces the print literally.
    eta_scheme : "semi_implicit" (default, positivity preserving) or "euler" (clipped at 0).
    """

    m: int = 3
    p: float = 0.07
    predefined_time: float = 20.0
    a: tuple[float, ...] = (1.0, 2.0, 2.0)
    d: tuple[float, ...] = (0.001, 0.01, 0.01)
    lam: tuple[float, ...] = (1.0, 0.07, 0.01)
    eta_hat0: tuple[float, ...] = (4.0, 2.0, 3.0)
    epsilon: float = 1e-3
    rho: float | None = 0.96
    rbf: RBFGrid = field(default_factory=RBFGrid)
    dt: float = 0.01
    reference: Any = None
    x1_includes_eta: bool = False
    zeta_m_switch: bool = True
    eta_scheme: str = "semi_implicit"

    def __post_init__(self) -> None:
        self.m = m = check_int("m", self.m, 1)
        self.p = check_open_interval("p", self.p, 0.0, 0.5)
        self.predefined_time = check_positive("predefined_time", self.predefined_time)
        self.a = float_tuple("a", self.a, m, check_positive)
        self.d = float_tuple("d", self.d, m, check_positive)
        self.lam = float_tuple("lambda", self.lam, m, check_positive)
        self.eta_hat0 = float_tuple("eta_hat0", self.eta_hat0, m, check_nonnegative)
        self.epsilon = check_positive("epsilon", self.epsilon)
        if self.rho is not None:
            self.rho = check_open_interval("rho", self.rho, 0.0, 1.0)
        if isinstance(self.rbf, Mapping):
            self.rbf = _config_from_dict(RBFGrid, self.rbf, "rbf")
        if not isinstance(self.rbf, RBFGrid):
            raise ConfigError(f"rbf must be a mapping of RBFGrid fields, got {self.rbf!r}")
        self.dt = check_positive("dt", self.dt)
        make_reference(self.reference)  # validates the spec (raises ConfigError)
        for name in ("x1_includes_eta", "zeta_m_switch"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        check_choice("eta_scheme", self.eta_scheme, ETA_SCHEMES)
        # Derived constants must be finite/representable (extreme but "valid" inputs).
        if not math.isfinite(self.tau1) or self.tau1 > 1e100:
            raise ConfigError(f"p * predefined_time too small: tau1 = {self.tau1!r} overflows")
        for i, (ai, di) in enumerate(zip(self.a, self.d)):
            if not (1e-100 < ai < 1e100):
                raise ConfigError(f"a[{i}] must lie in (1e-100, 1e100) (1/(2 a^2) must be "
                                  f"finite), got {ai!r}")
            if not (1e-100 < di < 1e100):
                raise ConfigError(f"d[{i}] must lie in (1e-100, 1e100) (d^2 must be "
                                  f"representable), got {di!r}")
        for i, li in enumerate(self.lam):
            if not (1e-100 < li < 1e100):
                raise ConfigError(f"lambda[{i}] must lie in (1e-100, 1e100), got {li!r}")

    # --- derived constants -------------------------------------------------------------
    @property
    def tau2(self) -> float:
        """tau2 = pi / (p T_j), in 1/s (Lemma 1, below (24))."""
        return math.pi / (self.p * self.predefined_time)

    @property
    def tau1(self) -> float:
        """tau1 = (2m)^p tau2, in 1/s (below (24))."""
        return (2.0 * self.m) ** self.p * self.tau2

    @property
    def kappa(self) -> float:
        """kappa = (1 - rho)/(1 + rho) of the quantizer (12); 0 without quantizer."""
        return 0.0 if self.rho is None else (1.0 - self.rho) / (1.0 + self.rho)

    # --- (de)serialisation -------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> BacksteppingConfig:
        """Build from a plain mapping (YAML key ``lambda``); unknown keys are an error."""
        return from_yaml_keys(cls, data, "controller config")

    @classmethod
    def from_yaml(cls, path: str | Path) -> BacksteppingConfig:
        """Load a YAML controller config: a path or a shipped name (``tuned``, ``paper``)."""
        from agents.paths import resolve_config

        return cls.from_dict(load_yaml(resolve_config(path, "controller", what="controller config")))

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping with the YAML key names (``lambda``), round-trips via from_dict."""
        return to_yaml_keys(self)
