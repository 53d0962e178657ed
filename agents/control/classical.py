"""The classical baseline: adaptive neural backstepping without the predefined-time terms.

``kind: classical`` -- :class:`ClassicalBackstepping` (configs/controller/classical.yaml)
    The paper's adaptive neural backstepping with the predefined-time terms removed: the
    infinite-time design the paper improves on. Same virtual controls and networks as
    :class:`~agents.control.backstepping.PredefinedTimeBackstepping` (it *is* that class, with the
    per-step coefficients of its law replaced)::

        chi_1 = x_1 - y_r,  chi_s = x_s - nu_{s-1}
        Gamma_s = chi_s / (2 a_s^2) eta^_s Phi_s^T Phi_s
        zeta_s  = Gamma_s + k_s chi_s                       (no sig^(1+-2p), no epsilon switch)
        nu_s    = -chi_s zeta_s^2 / sqrt(chi_s^2 zeta_s^2 + d_s^2)            (s < m)
        u       = -chi_m zeta_m^2 / ((1 - kappa) sqrt(chi_m^2 zeta_m^2 + d_m^2))
        eta^_s' = lambda_s chi_s^2 / (2 a_s^2) Phi_s^T Phi_s - sigma_s eta^_s   (Remark 6)

    k_s (1/s) are linear gains, sigma_s (1/s) the sigma-modification of Remark 6.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from agents.control._common import float_tuple, from_yaml_keys, to_yaml_keys
from agents.control.backstepping import BacksteppingConfig, PredefinedTimeBackstepping
from agents.control.rbf import RBFGrid
from predef_env.config import check_int, check_positive
from predef_env.config import from_dict as _config_from_dict

__all__ = ['ClassicalConfig', 'ClassicalBackstepping']


@dataclass
class ClassicalConfig:
    """Design parameters of :class:`ClassicalBackstepping`; YAML key ``lambda`` for :attr:`lam`.

    Attributes
    ----------
    m : order of the strict-feedback system (11).
    k : linear gains k_s of zeta_s = Gamma_s + k_s chi_s (1/s), length m, > 0.
    sigma : sigma-modification sigma_s of eta^_s' (Remark 6), 1/s, length m, > 0.
    a, d, lam, eta_hat0, rbf, x1_includes_eta, eta_scheme, reference : as in
        :class:`~agents.control.backstepping.BacksteppingConfig` (the paper's values by default).
    rho : quantization density (sets kappa in u), set from the environment by the rollout.
    dt : control period in s (set from the environment by the rollout).

    Default gains: k_s = tau1/2^(1+p) + tau2/2^(1-p) = 2.39 1/s, the paper's two power
    terms at |chi_s| = 1 (p = 0.07, T_j = 20 s), and sigma_s = tau2 = pi/(p T_j) = 2.24 1/s,
    the paper's linear decay rate: the classical law is then the paper's law with only the
    predefined-time (fractional-power) terms removed.
    """

    m: int = 3
    k: tuple[float, ...] = (2.39, 2.39, 2.39)
    sigma: tuple[float, ...] = (2.244, 2.244, 2.244)
    a: tuple[float, ...] = (1.0, 2.0, 2.0)
    d: tuple[float, ...] = (0.001, 0.01, 0.01)
    lam: tuple[float, ...] = (1.0, 0.07, 0.01)
    eta_hat0: tuple[float, ...] = (4.0, 2.0, 3.0)
    rho: float | None = 0.96
    rbf: RBFGrid = field(default_factory=RBFGrid)
    dt: float = 0.01
    reference: Any = None
    x1_includes_eta: bool = False
    eta_scheme: str = "semi_implicit"

    def __post_init__(self) -> None:
        self.m = m = check_int("m", self.m, 1)
        self.k = float_tuple("k", self.k, m, check_positive)
        self.sigma = float_tuple("sigma", self.sigma, m, check_positive)
        if isinstance(self.rbf, Mapping):
            self.rbf = _config_from_dict(RBFGrid, self.rbf, "rbf")
        # Everything shared with the paper's controller is validated by its config.
        self.backstepping_config()

    def backstepping_config(self) -> BacksteppingConfig:
        """The paper-controller config with the shared fields (p, T_j unused placeholders)."""
        return BacksteppingConfig(m=self.m, a=self.a, d=self.d, lam=self.lam,
                                  eta_hat0=self.eta_hat0, rho=self.rho, rbf=self.rbf, dt=self.dt,
                                  reference=self.reference, x1_includes_eta=self.x1_includes_eta,
                                  eta_scheme=self.eta_scheme)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> ClassicalConfig:
        """Build from a mapping (YAML key ``lambda``); unknown keys are a ConfigError."""
        return from_yaml_keys(cls, data, "classical controller config")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "classical", **to_yaml_keys(self)}


class ClassicalBackstepping(PredefinedTimeBackstepping):
    """Adaptive neural backstepping with linear gains and the Remark 6 adaptive law.

    A :class:`~agents.control.backstepping.PredefinedTimeBackstepping` whose per-step coefficients are
    replaced: the exponents 1 +- 2p become 1, the two power-term gains become (k_s, 0), the
    epsilon switch is off (a linear term has no singularity at chi = 0, Remark 5), and
    eta^_s' loses its eta^^(1+2p) term and decays at sigma_s instead of tau2. Networks,
    chi_s/nu_s/u, the batched law, the eta^ update schemes and the Policy interface are the
    paper controller's code.
    """

    kind = "classical"

    def __init__(self, config: ClassicalConfig | Mapping[str, Any] | None = None):
        if not isinstance(config, ClassicalConfig):
            config = ClassicalConfig.from_dict(config)
        super().__init__(config.backstepping_config())
        self.config = config  # type: ignore[assignment]
        m = self.m
        self.tau1 = self.tau2 = 0.0  # no predefined-time terms
        self._e1 = self._e2 = 1.0
        self._k1s = tuple(config.k)
        self._k2s = (0.0,) * m
        self._k3 = (0.0,) * m
        self._sig = tuple(config.sigma)
        self._switch = (False,) * m

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> ClassicalBackstepping:
        return cls(ClassicalConfig.from_dict(data))

    @classmethod
    def from_config(cls, path: Any) -> ClassicalBackstepping:
        from agents.paths import resolve_config
        from predef_env.config import load_yaml

        data = load_yaml(resolve_config(path, "controller", what="controller config"))
        data.pop("kind", None)
        return cls.from_dict(data)
