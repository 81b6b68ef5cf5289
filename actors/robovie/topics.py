"""Robovie II's topics, declared once: what its executer publishes and the channel it obeys.

Import them (``from actors.robovie.topics import JOINTS``) rather than spelling keys.
"""

from __future__ import annotations

from eica_async import Category, Topic, channel

from .messages import JointState

#: every joint's measured state (positions, velocities, error bits, the governor's mode),
#: published by the executer each cycle; Robot-Head turns it into the head's pose
JOINTS = Topic(Category.STATE, "joints", JointState,
               "every joint's measured state, each executer cycle")

#: the head: a gaze target {x, y, z} (world frame, m) or neck angles {neck_yaw, ...} (rad)
HEAD = channel("head", "the head: a gaze target {x, y, z} or neck angles")
