"""References evaluated for n rows at once: the vector env's per-row y_r and derivatives.

Each row (sub-environment) has its own drawn parameters, held in arrays, and
``derivatives(t, rows)`` returns y_r, y_r', .., y_r^(order) of every row, shape
(order + 1, len(t)), for t in s (y_r in rad, y_r^(k) in rad/s^k). The numbers are those of
the single env's :class:`~predef_env.reference.Reference` with the same parameters: the same
operations in the same order, so they agree to rounding (numpy's vectorised sin, cos and tanh
may differ from the scalar ones by an ulp; tests/predef_env/test_vector.py checks 1e-12).

- :class:`MultiSineRows`: ``sum_c A_c sin(w_c t + phi_c)`` per row
  (:class:`~predef_env.reference.RandomSmoothReference`'s draws);
- :class:`SwitchedRows`: one kind per row of a
  :class:`~predef_env.reference.SwitchedReference` (sine, multisine or smooth step), the kind
  as an index into ``reference.kinds`` and each kind's parameters in arrays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from predef_env.reference import (
    MultiSineReference,
    Reference,
    SineReference,
    SmoothStepReference,
    SwitchedReference,
)

__all__ = ["MultiSineRows", "SwitchedRows", "step_polynomials"]


class MultiSineRows:
    """Multi-sines with their own parameters in each of n rows (the vector env's references).

    Row i is ``sum_c A_ic sin(w_ic t + phi_ic)`` (no offset), as a
    :class:`MultiSineReference` with those parameters, and :meth:`derivatives` gives the
    same numbers as its ``derivatives`` (the same operations in the same order, with
    A w^k and the sign of each derivative's sin/cos precomputed when a row is set).

    Args:
        n: number of rows.
        n_components: sines per row.
        order: highest derivative returned.
    """

    def __init__(self, n: int, n_components: int, order: int):
        self.order = order
        self._omega = np.zeros((n_components, n))
        self._phase = np.zeros((n_components, n))
        # +-A w^k of derivative k = 2p + r at [p, r] (r = 0: with sin, 1: with cos), padded
        # to an even count, so one product with the stacked (sin, cos) covers every order.
        self._pairs = (order + 2) // 2
        self._coef = np.zeros((self._pairs, 2, n_components, n))

    def set_rows(self, rows: np.ndarray, amplitudes: np.ndarray, omegas: np.ndarray,
                 phases: np.ndarray) -> None:
        """Parameters of ``rows`` (k,): amplitudes, omegas (rad/s), phases (rad), each (k, C)."""
        a, w = np.asarray(amplitudes, dtype=float).T, np.asarray(omegas, dtype=float).T
        self._omega[:, rows] = w
        self._phase[:, rows] = np.asarray(phases, dtype=float).T
        for k in range(self.order + 1):
            # d^k/dt^k sin = sin, cos, -sin, -cos: the sign goes into the coefficient.
            self._coef[k // 2, k % 2][:, rows] = (a * w**k) * (1.0 if k % 4 < 2 else -1.0)

    def derivatives(self, t: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """y_r..y_r^(order) (order+1, len(t)) at times t (s) of ``rows`` (None: all rows)."""
        w, ph, coef = self._omega, self._phase, self._coef
        if rows is not None:
            w, ph, coef = w[:, rows], ph[:, rows], coef[..., rows]
        arg = w * t
        arg += ph
        trig = np.empty((2,) + arg.shape)
        np.sin(arg, out=trig[0])
        np.cos(arg, out=trig[1])
        terms = coef * trig  # (pairs, 2, C, n): the terms of every derivative
        # Summed over components in order, as MultiSineReference accumulates them.
        out = terms[:, :, 0].copy() if terms.shape[2] == 1 else terms[:, :, 0] + terms[:, :, 1]
        for c in range(2, terms.shape[2]):
            out += terms[:, :, c]
        return out.reshape(-1, arg.shape[1])[:self.order + 1]


def step_polynomials(width: np.ndarray, order: int) -> list[np.ndarray]:
    """P_0..P_order of :class:`~predef_env.reference.SmoothStepReference` for each width.

    Returns a list of (k + 2, n) coefficient arrays (lowest degree first; column i for
    ``width[i]``, s): P_0(T) = T, P_{k+1} = P_k' (1 - T^2) / width, computed as numpy's
    ``polyder`` and ``polymul`` compute them (j c_j, then the convolution with (1, 0, -1)).
    """
    width = np.asarray(width, dtype=float)
    polys = [np.zeros((2,) + width.shape)]
    polys[0][1] = 1.0
    for _ in range(order):
        prev = polys[-1]
        der = prev[1:] * np.arange(1, len(prev)).reshape((-1,) + (1,) * width.ndim)
        nxt = np.zeros((len(prev) + 1,) + width.shape)
        nxt[:-2] += der  # the convolution with 1 - T^2: der - der shifted by two degrees
        nxt[2:] -= der
        polys.append(nxt / width)
    return polys


class SwitchedRows:
    """n rows, each a reference drawn by a :class:`~predef_env.reference.SwitchedReference`.

    A sine is a multisine with one component (the others have amplitude 0), a smooth step
    ``level + A/2 P_k(tanh((t - t_step)/width))`` has all sine amplitudes 0 and a row of
    another kind has A = 0, so every row is evaluated by the same array code; adding the
    zero terms leaves each row's numbers as its own kind gives them.

    Args:
        n: number of rows.
        reference: the family the rows are drawn from (its ``kinds``, ``n_components``).
        order: highest derivative returned.
    """

    def __init__(self, n: int, reference: SwitchedReference, order: int):
        self.order = order
        self.kinds = list(reference.kinds)
        self.components = reference.n_components if "multisine" in self.kinds else 1
        self.kind = np.zeros(n, dtype=np.int64)  # index into kinds
        self._sines = MultiSineRows(n, self.components, order)
        self._half_amp = np.zeros(n)  # A/2 of a step (0 for sines)
        self._level = np.zeros(n)  # added to y_r: offset (+ A/2 for a step)
        self._t_step = np.zeros(n)
        self._width = np.ones(n)
        self._polys = step_polynomials(self._width, order)

    def set_rows(self, rows: np.ndarray, drawn: Sequence[tuple[str, Reference]]) -> None:
        """Parameters of ``rows`` (k,) from their draws (``SwitchedReference.draw``)."""
        k, c = len(rows), self.components
        amp, omega, phase = np.zeros((k, c)), np.zeros((k, c)), np.zeros((k, c))
        half, level, t_step, width = np.zeros(k), np.zeros(k), np.zeros(k), np.ones(k)
        kind = np.empty(k, dtype=np.int64)
        for j, (name, ref) in enumerate(drawn):
            kind[j] = self.kinds.index(name)
            if isinstance(ref, SineReference):
                amp[j, 0], omega[j, 0], phase[j, 0] = ref.amplitude, ref.omega, ref.phase
                level[j] = ref.offset
            elif isinstance(ref, MultiSineReference):
                amp[j], omega[j], phase[j] = ref.amplitudes, ref.omegas, ref.phases
                level[j] = ref.offset
            elif isinstance(ref, SmoothStepReference):
                half[j] = 0.5 * ref.amplitude
                level[j] = 0.5 * ref.amplitude + ref.offset
                t_step[j], width[j] = ref.t_step, ref.width
            else:
                raise TypeError(f"a switched reference draws sines, multisines and steps, got "
                                f"{type(ref).__name__}")
        self.kind[rows] = kind
        self._sines.set_rows(rows, amp, omega, phase)
        self._half_amp[rows], self._level[rows] = half, level
        self._t_step[rows], self._width[rows] = t_step, width
        for p, new in zip(self._polys, step_polynomials(width, self.order)):
            p[:, rows] = new

    def derivatives(self, t: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """y_r..y_r^(order) (order+1, len(t)) at times t (s) of ``rows`` (None: all rows)."""
        out = self._sines.derivatives(t, rows)
        half, level, t_step, width = self._half_amp, self._level, self._t_step, self._width
        polys = self._polys
        if rows is not None:
            half, level, t_step, width = half[rows], level[rows], t_step[rows], width[rows]
            polys = [p[:, rows] for p in polys]
        th = np.tanh((t - t_step) / width)
        for k, c in enumerate(polys):
            # Horner's rule as numpy.polynomial.polynomial.polyval evaluates it.
            acc = c[-1] + th * 0
            for i in range(2, len(c) + 1):
                acc = c[-i] + acc * th
            out[k] += half * acc
        out[0] += level
        return out
