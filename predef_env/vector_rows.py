"""EpisodeRows: the per-row episode of the vector env's ``"arrays"`` backend.

Everything a row of :class:`~predef_env.vector.QuantizedElectromechVectorEnv` draws at its
reset and reads while it steps, held as (N,) arrays (rows = sub-environments):

- the generators and draws (:class:`~predef_env.randomization.SubEnvRandomness`: x(0),
  parameter factors, reference parameters, disturbance phase, measurement noise);
- the plant: one shared :class:`~predef_env.dynamics.HeldInputIntegrator`, or under
  ``param_randomization`` a :class:`~predef_env.dynamics.PerRowIntegrator` with each row's
  parameters (``factors`` (N, 10), the :data:`~predef_env.plant.RANDOMIZED_PARAMS` order);
- the reference: shared (deterministic), :class:`~predef_env.reference_rows.MultiSineRows`
  (a :class:`~predef_env.reference.RandomSmoothReference`),
  :class:`~predef_env.reference_rows.SwitchedRows` (a
  :class:`~predef_env.reference.SwitchedReference`), or one deep copy per row of any other
  reference with a random reset (evaluated in a loop);
- the load disturbance's phase (rad) and the plant constants of
  :func:`~predef_env.step_terms.episode_constants` (``M``, ``L``, ``u_per_action``, ``q_factor``).

Units as in :mod:`predef_env.env`: t in s, x in rad, rad/s, rad/s^2, q = Q(u) in rad/s^3.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np

from predef_env.dynamics import HeldInputIntegrator, PerRowIntegrator
from predef_env.env import QuantizedElectromechEnv
from predef_env.plant import RANDOMIZED_PARAMS, ElectromechanicalPlant, StrictFeedbackPlant
from predef_env.randomization import SubEnvRandomness
from predef_env.reference import RandomSmoothReference, Reference, SwitchedReference
from predef_env.reference_rows import MultiSineRows, SwitchedRows
from predef_env.step_terms import episode_constants, load_disturbance

__all__ = ["EpisodeRows"]


class EpisodeRows:
    """The per-row episodes of n sub-environments that share ``env``'s config.

    Args:
        n: number of rows.
        env: the template single env (its public settings: config, plant, reference,
            integrator, disturbance, x0 settings, noise).
    """

    def __init__(self, n: int, env: QuantizedElectromechEnv):
        config = self.config = env.config
        self.n, self.order, self.dt = n, env.order, env.dt
        self.u_max = env.u_max
        self.reference = ref = env.reference
        self.disturbance = env.disturbance
        self._x0_fixed = env.x0_fixed
        if isinstance(ref, RandomSmoothReference):
            self.reference_kind = "random"
            self._ref_rows = MultiSineRows(n, ref.n_components, env.order)
        elif isinstance(ref, SwitchedReference):
            self.reference_kind = "switched"
            self._ref_rows = SwitchedRows(n, ref, env.order)
        elif type(ref).reset is Reference.reset:
            self.reference_kind = "shared"
        else:
            self.reference_kind = "copies"
            self._refs: list[Reference] = [copy.deepcopy(ref) for _ in range(n)]
        self.random = SubEnvRandomness(n, None if env.x0_fixed is not None else env.x0_range,
                                       config.param_randomization, ref,
                                       self.disturbance["random_phase"], env.noise_std)
        self.phase = np.zeros(n)
        self.nominal_integrator: HeldInputIntegrator = env.integrator
        randomized = bool(config.param_randomization)
        self._nominal_plant = env.plant
        self.factors = np.ones((n, len(RANDOMIZED_PARAMS))) if randomized else None
        self._plants = (PerRowIntegrator(n, config.dt, config.substeps, config.integrator)
                        if randomized else None)
        self._fraction = config.action_units == "supply_fraction"
        params = env.plant.params if isinstance(env.plant, ElectromechanicalPlant) else None
        consts = episode_constants(params, config.v0_max, env.u_max, self._fraction)
        self.M, self.L, self.u_per_action, q_factor = (np.full(n, c) for c in consts)
        self.q_factor = q_factor if self._fraction else None  # None: the factor is 1

    def start(self, rows: np.ndarray, seeds: Sequence[int | None] | None,
              x0_rows: list[Any] | None, max_observations: int) -> np.ndarray:
        """Start new episodes in ``rows`` (k,); returns their x(0) (k, m).

        seeds: per sub-environment (index i of ``seeds`` for row i), or None to keep the
        generators. x0_rows: the caller's x(0) per row (validated), or None to draw or use
        the config's. max_observations: 1 + the episode's step limit.
        """
        self.random.seed(rows, seeds)
        draw_x0 = x0_rows is None and self._x0_fixed is None
        draws = self.random.draw_episodes(rows, draw_x0, max_observations,
                                          self._refs if self.reference_kind == "copies" else None)
        if draws.x0 is not None:
            x0 = draws.x0
        elif x0_rows is not None:
            x0 = np.array(x0_rows, dtype=float).reshape(len(rows), self.order)
        else:
            x0 = np.tile(self._x0_fixed, (len(rows), 1))
        if draws.factors is not None:
            params = self._nominal_plant.params.scaled(draws.factors)
            self.factors[rows] = draws.factors
            self._plants.set_plants(rows, params)
            M, L, upa, qf = episode_constants(params, self.config.v0_max, self.u_max,
                                              self._fraction)
            self.M[rows], self.L[rows], self.u_per_action[rows] = M, L, upa
            if self.q_factor is not None:
                self.q_factor[rows] = qf
        if draws.amplitudes is not None:
            self._ref_rows.set_rows(rows, draws.amplitudes, draws.omegas, draws.phases)
        if draws.switched is not None:
            self._ref_rows.set_rows(rows, draws.switched)
        if draws.phase is not None:
            self.phase[rows] = draws.phase
        return x0

    def advance(self, x: np.ndarray, q: np.ndarray, k: np.ndarray) -> np.ndarray:
        """States (N, m) after the period that starts at step k (N,), Q(u) and d held."""
        dist = self.disturbance
        d = None
        if dist["on"]:
            d = load_disturbance(k, self.dt, dist["bias"], dist["amplitude"], dist["omega"],
                                 self.phase, np.sin)
        if self._plants is not None:  # one plant per row
            return self._plants.advance(x, q, d)
        return self.nominal_integrator.advance(x, q, d)

    def yr(self, k: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """y_r..y_r^(m) (m+1, len(k)) at t = k dt for ``rows`` (None: all)."""
        m, dt = self.order, self.dt
        if self.reference_kind == "shared":
            if k.size and k[0] == k[-1] and np.all(k == k[0]):  # in step: one time for all
                col = self.reference.derivatives_list(int(k[0]) * dt, m)
                return np.repeat(np.array(col)[:, None], k.size, axis=1)
            return self.reference.derivatives(k * dt, m)
        if self.reference_kind in ("random", "switched"):
            return self._ref_rows.derivatives(k * dt, rows)
        refs = self._refs if rows is None else [self._refs[i] for i in rows.tolist()]
        out = np.empty((m + 1, k.size))
        for j, (ref, kj) in enumerate(zip(refs, k.tolist())):
            out[:, j] = ref.derivatives_list(kj * dt, m)
        return out

    def plant(self, i: int) -> StrictFeedbackPlant:
        """Row i's plant in this episode (built on demand: rendering)."""
        if self.factors is None:
            return self.nominal_integrator.plant
        return ElectromechanicalPlant(self._nominal_plant.params.scaled(self.factors[i]),
                                      preset=self._nominal_plant.preset)
