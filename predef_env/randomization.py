"""The vector env's per-sub-environment randomness: episode draws and measurement noise.

Each sub-environment i of :class:`~predef_env.vector.QuantizedElectromechVectorEnv` has its
own generator (the ``np_random`` a single env reset with the same seed would have), and
:class:`SubEnvRandomness` consumes it in the single env's order
(:meth:`QuantizedElectromechEnv._draw_episode <predef_env.env.QuantizedElectromechEnv>`, then
one normal per noisy state and observation):

1. x(0) ~ U(-x0_range, x0_range) (unless given), then the ``param_randomization`` factors
   U(1-f, 1+f), one per :data:`~predef_env.plant.RANDOMIZED_PARAMS`;
2. the reference's parameters (:meth:`RandomSmoothReference.draw
   <predef_env.reference.RandomSmoothReference.draw>`: omegas, phases, a Dirichlet split;
   :meth:`SwitchedReference.draw <predef_env.reference.SwitchedReference.draw>`: a kind and
   its parameters), or ``reset(rng)`` of the sub-environment's own copy of any other
   reference with a random reset;
3. the disturbance phase U(0, 2 pi) (``random_phase``);
4. measurement noise: N(0, 1) per noisy state (std > 0, in state order) and observation,
   the reset observation first.

What the vector env does with the draws is array code; only the draws themselves are one
call per sub-environment and reset. Measurement noise would be one call per
sub-environment and step, so it is drawn in blocks of up to ``NOISE_BLOCK`` observations
(numpy's ``normal(size=k)`` gives the same numbers as k calls of ``normal()``), served by
indexing, and the generator is wound back to the last value used before the next episode
draws when an episode ends early (the block's start state is kept; the used count is drawn
again). The generators' states therefore run ahead of the single envs' by the unused part
of a block between resets; every value drawn from them is the single env's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from gymnasium.utils import seeding

from predef_env.plant import RANDOMIZED_PARAMS
from predef_env.reference import RandomSmoothReference, Reference, SwitchedReference

__all__ = ["SubEnvRandomness", "EpisodeDraws", "NOISE_BLOCK"]

NOISE_BLOCK = 256  # observations of noise drawn per call and sub-environment


class EpisodeDraws(NamedTuple):
    """The random start of k episodes (rows of the reset sub-environments).

    x0: (k, m) drawn x(0) (None where the caller gives x(0)). factors: (k, 10) plant
    parameter factors (None without randomisation). amplitudes, omegas, phases: (k, C)
    parameters of a :class:`RandomSmoothReference` (None otherwise). phase: (k,) disturbance
    phase, rad (None without ``random_phase``). switched: k (kind, reference) draws of a
    :class:`SwitchedReference` (None otherwise).
    """

    x0: np.ndarray | None
    factors: np.ndarray | None
    amplitudes: np.ndarray | None
    omegas: np.ndarray | None
    phases: np.ndarray | None
    phase: np.ndarray | None
    switched: list[tuple[str, Reference]] | None = None


class SubEnvRandomness:
    """The generators of n sub-environments and their draws (module docstring).

    Args:
        n: number of sub-environments.
        x0_range: (m,) half-widths of the x(0) draw; None when x(0) is fixed by the config.
        param_randomization: f of the factors U(1-f, 1+f) (0: none drawn).
        reference: the template's reference: a :class:`RandomSmoothReference` or a
            :class:`SwitchedReference` is drawn as parameters, any other reference with its
            own ``reset`` is reset per row in ``references`` (given to :meth:`draw_episodes`).
        random_phase: draw the disturbance phase.
        noise_std: (m,) measurement noise std per state (0: none drawn).
    """

    def __init__(self, n: int, x0_range: Sequence[float] | None, param_randomization: float,
                 reference: Reference, random_phase: bool, noise_std: Sequence[float]):
        self.n = n
        self.generators: list[np.random.Generator | None] = [None] * n
        self._x0_range = None if x0_range is None else np.asarray(x0_range, dtype=float)
        self._f = float(param_randomization)
        self._random_ref = reference if isinstance(reference, RandomSmoothReference) else None
        self._switched_ref = reference if isinstance(reference, SwitchedReference) else None
        self._reset_ref = (self._random_ref is None and self._switched_ref is None
                           and type(reference).reset is not Reference.reset)
        self._random_phase = bool(random_phase)
        std = np.asarray(noise_std, dtype=float)
        self._m = std.size
        self.noise_cols = np.flatnonzero(std)
        self.noise_scale = std[self.noise_cols]
        c = self.noise_cols.size
        if c:
            # Row i's block of N(0, 1) draws in rows i B .. i B + B - 1 (one column per state).
            self._block = NOISE_BLOCK
            self._buf = np.zeros((n * NOISE_BLOCK, c))
            self._offset = np.arange(n) * NOISE_BLOCK
            self._pos = np.zeros(n, dtype=np.int64)  # next unused observation of the block
            self._avail = np.zeros(n, dtype=np.int64)  # observations drawn into the block
            self._left = np.zeros(n, dtype=np.int64)  # observations the episode may still use
            self._block_start: list[Any] = [None] * n  # bit generator state before the block

    def seed(self, rows: np.ndarray, seeds: Sequence[int | None] | None) -> None:
        """New generators for rows with a seed (or none yet), as ``Env.reset(seed=...)``."""
        for i in rows.tolist():
            s = None if seeds is None else seeds[i]
            if s is not None or self.generators[i] is None:
                self.generators[i], _ = seeding.np_random(s)
                if self.noise_cols.size:
                    self._pos[i] = self._avail[i] = 0

    def draw_episodes(self, rows: np.ndarray, draw_x0: bool, max_observations: int,
                      references: list[Reference] | None = None) -> EpisodeDraws:
        """Draw the starts of the episodes of ``rows`` (k,), each from its own generator.

        draw_x0: draw x(0) (False when the caller gives it). max_observations: the most
        observations the episode can make (1 + its step limit): noise beyond it is not
        drawn ahead. references: the per-row copies of a reference with a random reset.

        Per row this makes one ``random`` call for every uniform of the single env's draws
        (x(0), factors, the reference's omegas and phases), one ``standard_exponential``
        call (the Dirichlet split) and one ``random`` call (the phase); the transforms are
        array code over the rows. They are numpy's own: ``Generator.uniform(low, high)`` is
        low + (high - low) U with U = ``random()``, and ``dirichlet`` with all alpha = 1
        normalises standard exponentials by the reciprocal of their running sum, so the
        numbers are the single env's bit for bit (tests/predef_env/test_vector.py checks it).
        """
        k = rows.size
        m = self._x0_range.size if draw_x0 and self._x0_range is not None else 0
        n_f = len(RANDOMIZED_PARAMS) if self._f else 0
        ref = self._random_ref
        c = 0 if ref is None else ref.n_components
        ranges = self._x0_range if m else np.zeros(0)
        low = np.concatenate([-ranges, np.full(n_f, 1.0 - self._f),
                              np.full(c, ref.omega_min if c else 0.0), np.zeros(c)])
        high = np.concatenate([ranges, np.full(n_f, 1.0 + self._f),
                               np.full(c, ref.omega_max if c else 0.0), np.full(c, 2.0 * math.pi)])
        width = low.size
        raw = np.empty((k, width))
        expo = np.empty((k, c))
        raw_phase = np.empty(k) if self._random_phase else None
        switched = None if self._switched_ref is None else []
        noisy = bool(self.noise_cols.size)
        if noisy:  # the episode's first block of noise: the next numbers drawn, all rows alike
            count = min(self._block, max_observations)
            used, drawn = self._pos[rows].tolist(), self._avail[rows].tolist()
            starts, buf, states = (rows * self._block).tolist(), self._buf, self._block_start
        gens = self.generators
        for j, i in enumerate(rows.tolist()):
            rng = gens[i]
            if noisy and used[j] < drawn[j]:
                self._rewind(i)
            if width:
                rng.random(out=raw[j])
            if c:
                rng.standard_exponential(out=expo[j])
            elif switched is not None:
                switched.append(self._switched_ref.draw(rng))
            elif self._reset_ref:
                references[i].reset(rng)
            if raw_phase is not None:
                raw_phase[j] = rng.random()
            if noisy:  # _refill, inline
                states[i] = rng.bit_generator.state
                rng.standard_normal(out=buf[starts[j]:starts[j] + count])
        if noisy:
            self._pos[rows], self._avail[rows] = 0, count
            self._left[rows] = max_observations - count
        u = low + (high - low) * raw
        x0 = u[:, :m] if m else None
        factors = u[:, m:m + n_f] if n_f else None
        phase = None if raw_phase is None else 0.0 + (2.0 * math.pi - 0.0) * raw_phase
        if not c:
            return EpisodeDraws(x0, factors, None, None, None, phase, switched)
        acc = expo[:, 0].copy()
        for col in range(1, c):  # the running sum, in order
            acc += expo[:, col]
        amplitudes = ref.amplitude * (expo * (1.0 / acc)[:, None])
        w0 = m + n_f
        return EpisodeDraws(x0, factors, amplitudes, u[:, w0:w0 + c], u[:, w0 + c:], phase)

    def noise(self, rows: np.ndarray | None = None, skip: np.ndarray | None = None
              ) -> np.ndarray:
        """Measurement noise (len(rows), m) for one observation of ``rows`` (None: all).

        Rows with ``skip[i]`` ((n,) bool; ended, about to be reset) draw nothing and get 0.
        """
        values = self.noise_columns(rows, skip)
        out = np.zeros((values.shape[1], self._m))
        out[:, self.noise_cols] = values.T
        return out

    def noise_columns(self, rows: np.ndarray | None = None, skip: np.ndarray | None = None
                      ) -> np.ndarray:
        """:meth:`noise` of the noisy states only: (len(noise_cols), len(rows)), std applied."""
        pos, avail = self._pos, self._avail
        if rows is None and skip is None:  # every row: one gather from the blocks
            for i in np.flatnonzero(pos >= avail).tolist():
                self._refill(i)
            values = self._gather(self._offset + pos)
            pos += 1
            return values
        rows = np.arange(self.n) if rows is None else rows
        draw = None if skip is None else ~skip[rows]
        use = rows if draw is None else rows[draw]
        for i in use[pos[use] >= avail[use]].tolist():
            self._refill(i)
        at = pos[use]
        values = self._gather(self._offset[use] + at)
        pos[use] = at + 1
        if draw is None:
            return values
        out = np.zeros((values.shape[0], rows.size))
        out[:, draw] = values
        return out

    def _gather(self, at: np.ndarray) -> np.ndarray:
        """Scaled noise (c, len(at)) at buffer rows ``at``: one 1-D take per state (a take
        along axis 0 of the (N B, c) buffer copies c values at a time, several times slower)."""
        c = self.noise_cols.size
        flat, at = self._buf.reshape(-1), at * c
        out = np.empty((c, at.size))
        for j in range(c):
            np.multiply(flat.take(at + j if j else at), self.noise_scale[j], out=out[j])
        return out

    def _refill(self, i: int) -> None:
        """Draw the next block of row i's noise (at most what its episode may still use).

        ``standard_normal`` is ``normal()`` with loc 0 and scale 1 (loc + scale z = z); the
        std is applied when a value is used, as the single env applies it.
        """
        rng = self.generators[i]
        count = int(min(self._block, self._left[i])) or self._block  # beyond the limit: any
        self._block_start[i] = rng.bit_generator.state
        start = int(self._offset[i])
        rng.standard_normal(out=self._buf[start:start + count])
        self._left[i] = max(0, self._left[i] - count)
        self._pos[i], self._avail[i] = 0, count

    def _rewind(self, i: int) -> None:
        """Put row i's generator just after its last noise value used (drop the rest)."""
        used, drawn = int(self._pos[i]), int(self._avail[i])
        if used < drawn:
            rng = self.generators[i]
            rng.bit_generator.state = self._block_start[i]
            if used:
                rng.standard_normal(used * self.noise_cols.size)
        self._pos[i] = self._avail[i] = 0
