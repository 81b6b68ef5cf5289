"""Head kinematics: neck angles ↔ head pose and line of sight in the world frame.

Conventions (world frame: right-handed, metres, z up; the robot at the origin facing +x):

- The neck's yaw, pitch and roll axes meet at ``head.neck_base`` (world frame).
- Head rotation ``R = Rz(yaw) · Ry(−pitch) · Rx(roll)``; its columns are the head's
  x (line of sight), y (left) and z (up) axes.
- Positive yaw turns the head to the robot's LEFT (+y); positive pitch looks UP
  (hence ``Ry(−pitch)``: a right-handed rotation about +y would tilt x downwards);
  positive roll tilts the head's top towards its right shoulder (right-handed about x).
- The head position is the eye point: ``neck_base + R · eye_offset``.

The inverse is closed-form because the eye point lies on the head's sagittal plane
(``eye_offset.y == 0``): yaw aims that plane at the target, then pitch solves
``ρ·sin(pitch − φ) = −eye_z`` so that the line of sight from the EYE point (not the
neck centre) passes through the target. Roll is 0. Results are clamped to the
joint limits (NaN stays NaN); the array methods work on arrays of any leading shape.

The arithmetic is the native core's (``native/src/kinematics.rs``): ``HeadKinematics``
is the native class built from a model. ``pose``/``neck_angles_for_target`` take arrays
(..., 3); ``pose_of``/``neck_angles_for_point`` are the same kernels for one set of
plain floats.
"""

from __future__ import annotations

import numpy as np

from eica_async import native as _native

from .model import RobovieModel


class HeadKinematics(_native.HeadKinematics):
    """Forward and inverse head kinematics for one ``RobovieModel`` (``lo``, ``hi``: (3,)
    [yaw, pitch, roll] limits, rad)."""

    def __new__(cls, model: RobovieModel) -> HeadKinematics:
        neck = [model.joint(n) for n in ("neck_yaw", "neck_pitch", "neck_roll")]
        return super().__new__(cls, [float(x) for x in model.head.neck_base],
                               [float(x) for x in model.head.eye_offset],
                               [float(j.min_pos) for j in neck], [float(j.max_pos) for j in neck])


def head_pose(model: RobovieModel, joint_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Head (position (3,), rotation (3, 3)) from all 11 joint positions (JOINT_NAMES order)."""
    q = np.asarray(joint_positions, dtype=float)
    return HeadKinematics(model).pose(q[..., :3])


def neck_angles_for_target(model: RobovieModel, point: np.ndarray) -> np.ndarray:
    """[neck_yaw, neck_pitch, neck_roll] (rad) that look at a world point, within limits."""
    return HeadKinematics(model).neck_angles_for_target(point)
