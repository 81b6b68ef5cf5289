"""The NumPy 3-vector helpers and index-tip mean of ``actors/gaze/attention.py`` as they were
before they became plain floats (main at bd63f42), kept as the test oracle."""

from __future__ import annotations

import math

import numpy as np

from actors.gaze.attention import L_INDEX, R_INDEX, Vec
from actors.gaze.messages import MarkerFrame


def index_tips(frames: list[MarkerFrame]) -> list[Vec]:
    out: list[Vec] = []
    for i in (L_INDEX, R_INDEX):
        seen = [f.positions[i] for f in frames if f.valid[i]]
        if seen:
            x, y, z = np.mean(np.asarray(seen, dtype=np.float64), axis=0).tolist()
            out.append((x, y, z))
    return out


def unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.full(3, math.nan)


def norm(v: np.ndarray) -> float:
    return float(np.linalg.norm(v))


def angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.acos(min(1.0, max(-1.0, float(np.dot(a, b)))))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.cross(a, b)


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(v * c + np.cross(axis, v) * s + axis * float(np.dot(axis, v)) * (1 - c))
