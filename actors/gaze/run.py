"""What one run of the gaze swarm on a scenario produced (the evaluation's raw material).

Everything here comes from what was published on the bus during the run: the
robot's head pose as the executer reported it, and the motor plans'
intentionality as the integrator's traces recorded it.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(slots=True)
class GazeRun:
    scenario: str
    noise_level: float            # 0.0 for the noise-free run, else 0.05 .. 1.00
    seed: int                     # the scenario's seed
    #: the robot's head pose from the executer's joint states (``state/joints``), one row per sample
    times: np.ndarray             # (N,) seconds
    robot_pos: np.ndarray         # (N, 3)
    robot_dir: np.ndarray         # (N, 3) unit line of sight
    #: the four motor plans' intentionality over time, from the integrator's traces
    plan_times: np.ndarray        # (M,)
    intentionality: dict[str, np.ndarray]   # plan name -> (M,)
    robot_s: float                # seconds of robot (virtual) time simulated
    wall_s: float                 # wall seconds the run took
