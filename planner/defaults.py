"""Defaults that more than one module (and the API, the CLI and the scene) rely on.

Each is defined here once; the option types, the request models and the command line take
their defaults from these names.
"""

from __future__ import annotations

__all__ = [
    "CONTENTS_FRACTION",
    "LEVEL_TOLERANCE_DEG",
    "PLAYBACK_RATE_HZ",
    "PLAYBACK_SPEED_FRACTION",
    "TILT_THRESHOLD_DEG",
    "WALL_M",
]

# Tilt of the primary's axis from vertical at which it pours (REFERENCE "Task completion":
# 30–45° is a fair default) [deg].
TILT_THRESHOLD_DEG = 40.0
# A scooping tool's bowl counts as carried level within this tilt of its axis from vertical
# [deg]: about the angle of repose of dry granular contents (rice, sugar: 30–35°), past
# which a heaped bowl starts to shed them.
LEVEL_TOLERANCE_DEG = 30.0
# A scooped passive's contents fill its cavity to this fraction of its depth: the tip must
# go below that surface to scoop.
CONTENTS_FRACTION = 0.5
# Wall thickness of a container when none is given [m].
WALL_M = 0.003
# Speed of an exported playback, as a fraction of each joint's velocity limit.
PLAYBACK_SPEED_FRACTION = 0.3
# Sample rate of an exported playback: the rate of Rethink's joint_recorder.py [Hz].
PLAYBACK_RATE_HZ = 100.0
