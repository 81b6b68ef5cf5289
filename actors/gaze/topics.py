"""The gaze controller's topics, declared once: the sensors' and the perception processes'.

Every actor of the controller names its inputs and outputs with these (``input_ports``,
``output_ports``, ``slot``, ``stream``, ``publish``), so a misspelt topic is an ImportError,
a wrong message type a mypy error, and ``eica graph configs/gaze.toml`` draws the wiring.
The robot's own topics (joint states, the head channel) are in ``actors.robovie.topics``.
"""

from __future__ import annotations

from eica_async import ArraySample, Category, Sample, Topic

from .messages import Annotation, Flag, GazeMapState, HeadPose, MarkerFrame, SoundBlock, Utterance

# --- sensors (the scenario player, a recording, or the real rig) ----------------------------
MARKERS = Topic(Category.SENSOR, "markers", MarkerFrame, "the motion capture's 28 markers")
HEAD_LAYOUT = Topic(Category.SENSOR, "head_layout", ArraySample,
                    "the head markers' layout (the rigid body's definition)")
SOUND = Topic(Category.SENSOR, "sound", SoundBlock, "blocks of the sound channel")
UTTERANCE = Topic(Category.SENSOR, "utterance", Utterance,
                  "the speech annotation (a recording whose Speaking comes from it)")
CONFIRMING_NOTE = Topic(Category.SENSOR, "confirming", Annotation,
                        "the scenario's confirming annotation (the paper's oracle)")
TRACKED_HEAD = Topic(Category.SENSOR, "head_pose", HeadPose,
                     "a head-pose tracker's poses of the human's head (an imported export)")

# --- percepts (the perception processes) ----------------------------------------------------
HUMAN_HEAD = Topic(Category.PERCEPT, "human_head", HeadPose, "the explainer's head pose")
HUMAN_HEAD_NOISE = Topic(Category.PERCEPT, "human_head_noise", Sample,
                         "Human-Head's fit residual over noise_ref_m ({'ratio': ...})")
ROBOT_HEAD = Topic(Category.PERCEPT, "robot_head", HeadPose,
                   "the robot's head pose (Robot-Head: joint states and kinematics)")
GAZE_MAP = Topic(Category.PERCEPT, "gaze_map", GazeMapState,
                 "the gaze map's mixture and the human's gaze focus")
HUMAN_GAZE = Topic(Category.PERCEPT, "human_gaze", HeadPose,
                   "where the human looks, inferred from a head that undershoots")
SPEAKING = Topic(Category.PERCEPT, "speaking", Flag, "whether the explainer speaks, how long")
CONFIRMING = Topic(Category.PERCEPT, "confirming", Flag, "whether the explainer confirms")
