"""The test oracle of Gaze-Map's scene points (``GazeMapProcess._parts``, now
native/src/scene.rs) in plain Python, as it was at main 9989772 (docs/decisions/0212)."""

from __future__ import annotations

import math

import numpy as np

Vec3 = tuple[float, float, float]
_NAN3 = (math.nan, math.nan, math.nan)


class ScenePoints:
    def __init__(self, first: int, count: int, smoothing_s: float) -> None:
        self.rows = slice(first, first + count)
        self.smoothing_s = smoothing_s
        self._scene: list[Vec3] | None = None
        self._scene_t = 0.0

    def update(self, positions: np.ndarray, valid: np.ndarray, now: float) -> list[Vec3]:
        pos = positions[self.rows].astype(np.float64).tolist()
        ok = valid[self.rows].tolist()
        old = self._scene
        scene: list[Vec3]
        if old is None:
            scene = [(x, y, z) if v else _NAN3 for (x, y, z), v in zip(pos, ok, strict=True)]
        else:
            tau = self.smoothing_s
            a = 1.0 if tau <= 0 else 1.0 - math.exp(-max(0.0, now - self._scene_t) / tau)
            scene = []
            for (x, y, z), v, (sx, sy, sz) in zip(pos, ok, old, strict=True):
                if not v:
                    scene.append((sx, sy, sz))
                elif sx != sx:  # not seen before: the first sample as it is
                    scene.append((x, y, z))
                else:
                    scene.append((sx + a * (x - sx), sy + a * (y - sy), sz + a * (z - sz)))
        self._scene = scene
        self._scene_t = now
        return [row for row in scene if row[0] == row[0]]
