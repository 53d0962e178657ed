"""VectorFrames: the vector env's rendering (reads its step infos, never its dynamics).

Keeps the last steps' (t, x1, e, u, Q(u)) of sub-environments 0..k-1 from the infos that
:class:`~predef_env.vector.QuantizedElectromechVectorEnv` returns, and draws them with
:class:`predef_env.rendering.FrameRenderer`: ``"rgb_array"`` returns one uint8 (H, W, 3)
frame per rendered sub-environment (SB3's ``VecEnv.render`` tiles them), ``"human"`` shows
them tiled in a window. pygame is imported only here, on the first frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from predef_env.plant import StrictFeedbackPlant

__all__ = ["VectorFrames"]


class VectorFrames:
    """Traces and frames of the first ``k`` sub-environments.

    Args:
        mode: ``"rgb_array"`` or ``"human"``.
        k: number of rendered sub-environments (0..k-1).
        dt: control period (s); T: predefined time T_j (s); band: the reward band (rad).
        quantizer: the env's quantizer (its levels are drawn).
        fps: frames per second of the ``"human"`` window.
    """

    def __init__(self, mode: str, k: int, dt: float, T: float, band: float, quantizer: Any,
                 fps: int):
        from predef_env.rendering import WINDOW_S, TraceBuffer

        self.mode = mode
        self.traces = [TraceBuffer(int(math.ceil(WINDOW_S / dt)) + 2) for _ in range(k)]
        self._args = (T, band, quantizer)
        self._fps = fps
        self._renderer = self.window = None  # the "human" window, once shown

    def record(self, info: dict[str, Any], idx: np.ndarray, reset: bool = False) -> None:
        """Append the rendered sub-envs among idx (info: (len(idx),) arrays of those rows)."""
        for j, i in enumerate(idx.tolist()):
            if i < len(self.traces):
                if reset:
                    self.traces[i].clear()
                e = float(info["e"][j])
                self.traces[i].append(float(info["t"][j]), e + float(info["yr"][j]), e,
                                      float(info["u"][j]), float(info["q"][j]))

    def render(self, plant_of: Callable[[int], StrictFeedbackPlant]
               ) -> tuple[np.ndarray, ...] | None:
        """The frames (``"rgb_array"``) or None after showing them (``"human"``).

        plant_of(i): sub-environment i's plant (for the armature voltage label).
        """
        from predef_env import rendering

        if self._renderer is None:
            self._renderer = rendering.FrameRenderer(*self._args)
        frames = tuple(self._renderer.draw(tr, rendering.armature_voltage(plant_of(i),
                                                                          tr.last()[4]))
                       for i, tr in enumerate(self.traces))
        if self.mode == "rgb_array":
            return frames
        if self.window is None:
            self.window = rendering.HumanWindow(self._fps)
        self.window.show(rendering.tile_frames(frames))
        return None

    def close(self) -> None:
        if self.window is not None:
            self.window.close()
            self.window = None
