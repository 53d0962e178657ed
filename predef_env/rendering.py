"""Frames of the environment: the link, the tracking error and the quantized input.

Reads only what the environments record for rendering (a :class:`TraceBuffer` of the last
steps' ``(t, x1, e, u, q)``) and writes nothing back, so a trajectory is the same with and
without a render mode. :class:`FrameRenderer` draws one ``rgb_array`` frame, a uint8 array
(H, W, 3) (default 640 x 400), with pygame on an off-screen surface, as Gymnasium's
``classic_control/pendulum.py`` does:

=============  ==========================================================================
left panel     t (s), T_j (s) and the armature voltage v0 = M L Q(u) (V; Q(u) in rad/s^3
               for a plant without one) printed; the link at angle x1 (rad, 0 = hanging
               down, counter-clockwise positive) in red over a grey ghost at y_r = x1 - e
top chart      e = x1 - y_r (rad) over the trailing window (default 5 s), the +-band of the
               reward's bonus (shaded from T_j on) and a vertical T_j marker
bottom chart   u (blue) and Q(u) (orange) as held steps (rad/s^3), with the quantizer's
               levels as faint lines wherever they lie at least 3 pixels apart
=============  ==========================================================================

Each chart scales itself to the window's largest magnitude (printed at its top left).
:class:`HumanWindow` shows frames in a pygame window at a given rate ("human" mode), and
:func:`tile_frames` puts several sub-environments' frames in a grid (the vector env).

pygame comes with the ``render`` extra: ``pip install "predef-env[render]"``; without it,
:func:`import_pygame` raises :class:`gymnasium.error.DependencyNotInstalled` naming it. Headless
machines need no display for ``rgb_array``; ``human`` there needs ``SDL_VIDEODRIVER=dummy``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from predef_env.plant import ElectromechanicalPlant, StrictFeedbackPlant
from predef_env.quantizer import (
    HysteresisQuantizer,
    LogarithmicQuantizer,
    Quantizer,
    UniformQuantizer,
)

__all__ = ["TraceBuffer", "FrameRenderer", "HumanWindow", "tile_frames", "quantizer_levels",
           "armature_voltage", "import_pygame"]

INSTALL_HINT = 'pip install "predef-env[render]"'
FRAME_SIZE = (640, 400)  # (W, H), pixels
WINDOW_S = 5.0  # trailing window of the strip charts, s

_BG, _INK, _GRID = (255, 255, 255), (40, 40, 40), (225, 225, 225)
_LINK, _GHOST, _BAND = (204, 77, 77), (185, 185, 185), (215, 240, 215)
_U, _Q, _LEVEL, _TJ = (60, 110, 200), (235, 140, 30), (238, 226, 205), (120, 60, 160)


def import_pygame() -> Any:
    """pygame, imported on first use; DependencyNotInstalled naming the extra without it."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:
        raise DependencyNotInstalled(
            f"rendering needs pygame, which is not installed: run `{INSTALL_HINT}`") from exc
    return pygame


class TraceBuffer:
    """Ring buffer of the last ``capacity`` steps' (t, x1, e, u, q), for rendering only.

    t (s), x1 (rad), e = x1 - y_r (rad), u (applied action, rad/s^3), q = Q(u) (rad/s^3; u
    and q were held over the period that ends at t). An entry with a time earlier than the
    last one (a new episode) clears the buffer first.
    """

    def __init__(self, capacity: int):
        self.capacity = max(2, int(capacity))
        self._data = np.zeros((self.capacity, 5))
        self._n = 0  # entries written since the last clear

    def clear(self) -> None:
        self._n = 0

    def __len__(self) -> int:
        return min(self._n, self.capacity)

    def append(self, t: float, x1: float, e: float, u: float, q: float) -> None:
        if self._n and t < self._data[(self._n - 1) % self.capacity, 0]:
            self._n = 0
        self._data[self._n % self.capacity] = (t, x1, e, u, q)
        self._n += 1

    def last(self) -> np.ndarray:
        """The latest entry (5,): t, x1, e, u, q (zeros when empty)."""
        return self._data[(self._n - 1) % self.capacity].copy() if self._n else np.zeros(5)

    def view(self) -> np.ndarray:
        """The entries in time order, (len, 5): columns t, x1, e, u, q (a copy)."""
        n, c = self._n, self.capacity
        if n <= c:
            return self._data[:n].copy()
        i = n % c
        return np.concatenate([self._data[i:], self._data[:i]])


def _geometric_levels(u_min: float, rho: float, hi: float) -> np.ndarray:
    """u_i = u_min rho^(1-i) for i = 1, 2, ... up to hi."""
    if hi < u_min:
        return np.zeros(0)
    n = int(math.log(hi / u_min) / -math.log(rho)) + 1
    return u_min * rho ** (1.0 - np.arange(1, n + 1))


def _hysteresis_levels(q: HysteresisQuantizer, hi: float) -> np.ndarray:
    u_i = _geometric_levels(q.u_min, q.rho, hi)
    return np.sort(np.concatenate([u_i, u_i * (1.0 + q.kappa)]))


def _uniform_levels(q: UniformQuantizer, hi: float) -> np.ndarray:
    return q.step * np.arange(1, int(hi / q.step) + 1)


# Positive output levels of each quantizer kind up to a magnitude (Identity: none).
_LEVELS = {
    HysteresisQuantizer: _hysteresis_levels,
    LogarithmicQuantizer: lambda q, hi: _geometric_levels(q.u_min, q.rho, hi),
    UniformQuantizer: _uniform_levels,
}


def quantizer_levels(quantizer: Quantizer, hi: float) -> np.ndarray:
    """The quantizer's positive output levels up to magnitude hi, increasing (may be empty)."""
    fn = _LEVELS.get(type(quantizer))
    if fn is None or not math.isfinite(hi) or hi <= 0:
        return np.zeros(0)
    return fn(quantizer, min(hi, 1e12))


def armature_voltage(plant: StrictFeedbackPlant, q: float) -> float | None:
    """Armature voltage v0 = M L Q(u) (V) of the electromechanical plant (else None)."""
    if isinstance(plant, ElectromechanicalPlant) and math.isfinite(q):
        return plant.voltage_from_u(q)
    return None


def tile_frames(frames: list[np.ndarray] | tuple[np.ndarray, ...]) -> np.ndarray:
    """Frames of equal shape (H, W, 3) in a grid, row by row, black padding.

    ceil(sqrt(n)) rows of ceil(n / rows) frames, as SB3's ``tile_images``: the human window of
    the vector env and SB3's ``VecEnv.render`` show the same picture.
    """
    frames = [np.asarray(f) for f in frames]
    n = len(frames)
    rows = int(math.ceil(math.sqrt(n)))
    cols = int(math.ceil(n / rows))
    h, w, c = frames[0].shape
    out = np.zeros((rows * h, cols * w, c), dtype=np.uint8)
    for i, f in enumerate(frames):
        r, k = divmod(i, cols)
        out[r * h:(r + 1) * h, k * w:(k + 1) * w] = f
    return out


class FrameRenderer:
    """Draws ``rgb_array`` frames from a :class:`TraceBuffer` (layout in the module docstring).

    Args:
        predefined_time: T_j (s), marked on the error chart.
        band: half-width of the reward's band on e (rad).
        quantizer: the env's quantizer (its levels are drawn; its state is not read).
        window_s: trailing window of the charts (s).
        size: frame (width, height) in pixels.
    """

    def __init__(self, predefined_time: float, band: float, quantizer: Quantizer,
                 window_s: float = WINDOW_S, size: tuple[int, int] = FRAME_SIZE):
        self.pygame = pg = import_pygame()
        pg.font.init()
        self.T, self.band, self.quantizer, self.window_s = predefined_time, band, quantizer, window_s
        self.size = w, h = int(size[0]), int(size[1])
        self.surface = pg.Surface((w, h))
        self.font = pg.font.Font(None, max(12, h // 22))
        self.small = pg.font.Font(None, max(10, h // 28))
        left = int(0.36 * w)
        pad = max(4, h // 40)
        chart_h = (h - 3 * pad) // 2
        self._link_box = pg.Rect(0, 0, left, h)
        self._e_box = pg.Rect(left + pad, pad, w - left - 2 * pad, chart_h)
        self._u_box = pg.Rect(left + pad, 2 * pad + chart_h, w - left - 2 * pad, chart_h)
        self._levels_cache: tuple[float, np.ndarray] = (-1.0, np.zeros(0))

    def draw(self, trace: TraceBuffer, voltage: float | None = None) -> np.ndarray:
        """One frame (H, W, 3) uint8 of the trace; voltage: v0 (V) of the last Q(u), or None."""
        surf = self.surface
        surf.fill(_BG)
        data = trace.view()
        if len(data) == 0:
            data = np.zeros((1, 5))
        data = np.nan_to_num(data, nan=0.0, posinf=1e12, neginf=-1e12)
        t, x1, e = data[-1, 0], data[-1, 1], data[-1, 2]
        self._draw_link(x1, x1 - e)
        q = data[-1, 4]
        lines = [f"t = {t:6.2f} s", f"T_j = {self.T:g} s",
                 f"v0 = {voltage:+.2f} V" if voltage is not None else f"Q(u) = {q:+.3g}"]
        for i, text in enumerate(lines):
            surf.blit(self.font.render(text, True, _INK), (8, 6 + i * self.font.get_linesize()))
        t0 = max(0.0, t - self.window_s)
        self._draw_e_chart(data, t0)
        self._draw_u_chart(data, t0)
        raw = bytearray(self.pygame.image.tobytes(surf, "RGB"))  # writable, row-major
        return np.frombuffer(raw, dtype=np.uint8).reshape(self.size[1], self.size[0], 3)

    # --- parts ---------------------------------------------------------------------------
    def _draw_link(self, angle: float, ghost: float) -> None:
        pg, box = self.pygame, self._link_box
        cx, cy = box.centerx, box.y + int(0.6 * box.height)
        r = int(0.38 * min(box.width, box.height))
        width = max(3, r // 10)

        def tip(a: float) -> tuple[int, int]:
            return int(cx + r * math.sin(a)), int(cy + r * math.cos(a))

        pg.draw.circle(self.surface, _GRID, (cx, cy), r, 1)
        pg.draw.line(self.surface, _GHOST, (cx, cy), tip(ghost), width)
        pg.draw.circle(self.surface, _GHOST, tip(ghost), width, 2)
        pg.draw.line(self.surface, _LINK, (cx, cy), tip(angle), width)
        pg.draw.circle(self.surface, _LINK, tip(angle), width)
        pg.draw.circle(self.surface, _INK, (cx, cy), max(2, width // 2 + 1))
        self.surface.blit(self.small.render("red: x1   grey: y_r", True, _INK),
                          (8, box.bottom - self.small.get_linesize() - 4))

    def _frame_axes(self, box: Any, title: str, half: float) -> None:
        pg = self.pygame
        pg.draw.rect(self.surface, _INK, box, 1)
        pg.draw.line(self.surface, _GRID, (box.x + 1, box.centery), (box.right - 2, box.centery))
        self.surface.blit(self.small.render(f"{title}   scale +-{half:.3g}", True, _INK),
                          (box.x + 4, box.y + 3))

    def _xy(self, box: Any, t0: float, t: np.ndarray, v: np.ndarray, half: float) -> list:
        x = box.x + (t - t0) / self.window_s * (box.width - 1)
        y = box.centery - np.clip(v / half, -1.0, 1.0) * (box.height / 2 - 2)
        return np.stack([x, y], axis=1).tolist()

    def _draw_e_chart(self, data: np.ndarray, t0: float) -> None:
        pg, box, surf = self.pygame, self._e_box, self.surface
        t, e = data[:, 0], data[:, 2]
        half = max(1.15 * float(np.max(np.abs(e))), 2.0 * self.band)
        band_px = self.band / half * (box.height / 2 - 2)
        x_tj = box.x + (self.T - t0) / self.window_s * (box.width - 1)
        x_band = int(min(max(x_tj, box.x), box.right))  # band shaded from T_j on
        if x_band < box.right:
            pg.draw.rect(surf, _BAND, (x_band, box.centery - band_px, box.right - x_band,
                                       2 * band_px + 1))
        for s in (-1, 1):
            y = box.centery - s * band_px
            pg.draw.line(surf, (120, 180, 120), (box.x, y), (box.right - 1, y))
        self._frame_axes(box, "e = x1 - y_r (rad), +-band", half)
        if box.x <= x_tj <= box.right:
            pg.draw.line(surf, _TJ, (x_tj, box.y), (x_tj, box.bottom - 1), 2)
            surf.blit(self.small.render("T_j", True, _TJ), (x_tj + 3, box.bottom - 16))
        if len(t) > 1:
            pg.draw.lines(surf, _INK, False, self._xy(box, t0, t, e, half), 2)

    def _levels(self, half: float) -> np.ndarray:
        if self._levels_cache[0] != half:
            self._levels_cache = (half, quantizer_levels(self.quantizer, half))
        return self._levels_cache[1]

    def _draw_u_chart(self, data: np.ndarray, t0: float) -> None:
        pg, box, surf = self.pygame, self._u_box, self.surface
        t, u, q = data[:, 0], data[:, 3], data[:, 4]
        peak = max(float(np.max(np.abs(u))), float(np.max(np.abs(q))))
        half = 1.15 * max(peak, 2.0 * self.quantizer.u_min, 1e-9)
        half = float(2.0 ** math.ceil(math.log2(half)))  # stable scale (and level cache)
        scale = (box.height / 2 - 2) / half
        last = -1e9
        for level in self._levels(half):  # levels at least 3 px apart
            if (level - last) * scale >= 3.0:
                for s in (-1, 1):
                    y = box.centery - s * level * scale
                    pg.draw.line(surf, _LEVEL, (box.x + 1, y), (box.right - 2, y))
                last = level
        self._frame_axes(box, "u (blue), Q(u) (orange), levels (rad/s^3)", half)
        if len(t) > 1:  # held over (t_{k-1}, t_k]: steps
            ts = np.repeat(t, 2)[1:-1]
            for v, color, width in ((q, _Q, 2), (u, _U, 1)):
                pg.draw.lines(surf, color, False, self._xy(box, t0, ts, np.repeat(v[1:], 2), half),
                              width)


class HumanWindow:
    """A pygame window that shows frames at ``fps`` frames per second ("human" mode)."""

    def __init__(self, fps: float, title: str = "predef_env"):
        self.pygame = import_pygame()
        self.fps, self.title = fps, title
        self.screen = None
        self.clock = None

    def show(self, frame: np.ndarray) -> None:
        pg = self.pygame
        h, w = frame.shape[:2]
        if self.screen is None or self.screen.get_size() != (w, h):
            pg.display.init()
            pg.display.set_caption(self.title)
            self.screen = pg.display.set_mode((w, h))
            self.clock = pg.time.Clock()
        self.screen.blit(pg.surfarray.make_surface(np.swapaxes(frame, 0, 1)), (0, 0))
        pg.event.pump()
        self.clock.tick(self.fps)
        pg.display.flip()

    def close(self) -> None:
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None
