"""Head kinematics as plain NumPy/Python: the test oracle of native/src/kinematics.rs (the
implementation the project had before, class renamed ``OracleKinematics``)."""
# ruff: noqa
# mypy: ignore-errors

from __future__ import annotations


import math

import numpy as np

from actors.robovie.model import RobovieModel


class OracleKinematics:
    """Forward and inverse head kinematics for one ``RobovieModel``."""

    def __init__(self, model: RobovieModel) -> None:
        self._base = np.array(model.head.neck_base, dtype=float)
        self._eye = np.array(model.head.eye_offset, dtype=float)
        neck = [model.joint(n) for n in ("neck_yaw", "neck_pitch", "neck_roll")]
        self.lo = np.array([j.min_pos for j in neck])
        self.hi = np.array([j.max_pos for j in neck])
        # Plain floats for the one-point paths (a dozen numpy calls on 3-vectors cost more).
        self._base_t = tuple(float(x) for x in self._base)
        self._eye_t = tuple(float(x) for x in self._eye)
        self._lims = tuple((float(a), float(b)) for a, b in zip(self.lo, self.hi, strict=True))

    def rotation(self, neck: np.ndarray) -> np.ndarray:
        """Head rotations (..., 3, 3) from neck angles (..., 3) as [yaw, pitch, roll]."""
        a = np.asarray(neck, dtype=float)
        cy, sy = np.cos(a[..., 0]), np.sin(a[..., 0])
        cp, sp = np.cos(a[..., 1]), np.sin(a[..., 1])
        cr, sr = np.cos(a[..., 2]), np.sin(a[..., 2])
        r = np.empty((*a.shape[:-1], 3, 3))
        # Rz(y) · Ry(−p) · Rx(r), multiplied out.
        r[..., 0, 0] = cy * cp
        r[..., 1, 0] = sy * cp
        r[..., 2, 0] = sp
        r[..., 0, 1] = -sy * cr + cy * -sp * sr
        r[..., 1, 1] = cy * cr + sy * -sp * sr
        r[..., 2, 1] = cp * sr
        r[..., 0, 2] = sy * sr + cy * -sp * cr
        r[..., 1, 2] = -cy * sr + sy * -sp * cr
        r[..., 2, 2] = cp * cr
        return r

    def pose(self, neck: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(head position (..., 3), rotation (..., 3, 3)) in the world frame."""
        rot = self.rotation(neck)
        return self._base + rot @ self._eye, rot

    def line_of_sight(self, neck: np.ndarray) -> np.ndarray:
        """Unit forward vector (..., 3) of the head in the world frame."""
        return self.rotation(neck)[..., :, 0]

    def pose_of(self, yaw: float, pitch: float, roll: float) -> tuple[
            tuple[float, float, float], tuple[float, float, float]]:
        """One pose as plain floats: (head position, line of sight); the same arithmetic as
        ``pose`` for a single set of angles, written for the per-call cost."""
        cy, sy = math.cos(yaw), math.sin(yaw)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cr, sr = math.cos(roll), math.sin(roll)
        r00, r10, r20 = cy * cp, sy * cp, sp
        r01 = -sy * cr + cy * -sp * sr
        r11 = cy * cr + sy * -sp * sr
        r21 = cp * sr
        r02 = sy * sr + cy * -sp * cr
        r12 = -cy * sr + sy * -sp * cr
        r22 = cp * cr
        bx, by, bz = self._base_t
        ex, ey, ez = self._eye_t
        position = (bx + (r00 * ex + r01 * ey + r02 * ez), by + (r10 * ex + r11 * ey + r12 * ez),
                    bz + (r20 * ex + r21 * ey + r22 * ez))
        return position, (r00, r10, r20)

    def neck_angles_for_point(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """``neck_angles_for_target`` for one point, as plain floats (the executer's path)."""
        bx, by, bz = self._base_t
        dx, dy, dz = x - bx, y - by, z - bz
        (ylo, yhi), (plo, phi_), (rlo, rhi) = self._lims
        yaw = min(max(math.atan2(dy, dx), ylo), yhi)
        h = dx * math.cos(yaw) + dy * math.sin(yaw)
        rho = math.hypot(h, dz)
        phi = math.atan2(dz, h)
        ratio = self._eye_t[2] / rho if rho > 0 else 0.0
        pitch = min(max(phi - math.asin(min(max(ratio, -1.0), 1.0)), plo), phi_)
        roll = min(max(0.0, rlo), rhi)
        return yaw, pitch, roll

    def neck_angles_for_target(self, point: np.ndarray) -> np.ndarray:
        """Neck angles (..., 3) that look at ``point`` (..., 3), clamped to the limits, roll 0."""
        p = np.asarray(point, dtype=float)
        d = p - self._base
        yaw = np.clip(np.arctan2(d[..., 1], d[..., 0]), self.lo[0], self.hi[0])
        # Distance along the (possibly clamped) heading: the plane the pitch works in.
        h = d[..., 0] * np.cos(yaw) + d[..., 1] * np.sin(yaw)
        rho = np.hypot(h, d[..., 2])
        phi = np.arctan2(d[..., 2], h)
        # A target inside the head sphere has no exact solution; aim at it from the neck.
        ratio = np.divide(self._eye[2], rho, out=np.zeros_like(rho), where=rho > 0)
        pitch = np.clip(phi - np.arcsin(np.clip(ratio, -1.0, 1.0)), self.lo[1], self.hi[1])
        roll = np.clip(np.zeros_like(yaw), self.lo[2], self.hi[2])
        return np.stack([yaw, pitch, roll], axis=-1)


def head_pose(model: RobovieModel, joint_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Head (position (3,), rotation (3, 3)) from all 11 joint positions (JOINT_NAMES order)."""
    q = np.asarray(joint_positions, dtype=float)
    return OracleKinematics(model).pose(q[..., :3])


def neck_angles_for_target(model: RobovieModel, point: np.ndarray) -> np.ndarray:
    """[neck_yaw, neck_pitch, neck_roll] (rad) that look at a world point, within limits."""
    return OracleKinematics(model).neck_angles_for_target(point)
