"""Closed-form kinematics of the wx250s arm in its vertical plane (forearm_roll = wrist_rotate = 0).

With the two roll joints fixed at zero the arm is a waist rotation followed by a planar
three-link chain (shoulder, elbow, wrist_angle). The tool point (the URDF's ee_gripper_link)
is then a closed-form function of four angles, and so is its inverse.
"""

from __future__ import annotations

import math

import numpy as np

SHOULDER_HEIGHT = 0.072 + 0.03865  # base -> shoulder axis (m)
UPPER_ARM = (0.04975, 0.25)  # shoulder -> elbow at q = 0, (forward, up)
FOREARM = 0.175 + 0.075  # elbow -> wrist_angle axis
HAND = 0.065 + 0.093575  # wrist_angle axis -> tool point

_L1 = math.hypot(*UPPER_ARM)
_UPPER_ARM_ANGLE = math.atan2(UPPER_ARM[1], UPPER_ARM[0])  # above horizontal at q = 0


class UnreachableError(ValueError):
    """The requested tool pose lies outside the arm's reach."""


def forward(q: np.ndarray) -> tuple[np.ndarray, float]:
    """Tool point (x, y, z) in the base frame and the tool pitch below horizontal.

    Args:
        q: waist, shoulder, elbow, wrist_angle (rad).
    """
    waist, shoulder, elbow, wrist = (float(v) for v in q[:4])
    a1 = shoulder - _UPPER_ARM_ANGLE  # angles measured below horizontal
    a2 = shoulder + elbow
    a3 = a2 + wrist
    r = _L1 * math.cos(a1) + FOREARM * math.cos(a2) + HAND * math.cos(a3)
    z = SHOULDER_HEIGHT - _L1 * math.sin(a1) - FOREARM * math.sin(a2) - HAND * math.sin(a3)
    return np.array([r * math.cos(waist), r * math.sin(waist), z]), a3


def inverse(pos: np.ndarray, pitch: float = math.pi / 2) -> np.ndarray:
    """Joint angles (waist, shoulder, elbow, wrist_angle) that put the tool point at `pos`.

    The elbow-up solution.

    Args:
        pos: tool point (x, y, z) in the base frame (m).
        pitch: tool angle below horizontal (rad); pi/2 points the fingers straight down.

    Raises:
        UnreachableError: when the wrist point is out of the two-link reach.
    """
    x, y, z = (float(v) for v in pos)
    waist = math.atan2(y, x)
    r = math.hypot(x, y)
    wr = r - HAND * math.cos(pitch)
    wz = z + HAND * math.sin(pitch) - SHOULDER_HEIGHT
    d2 = wr * wr + wz * wz
    cos_g = (d2 - _L1 * _L1 - FOREARM * FOREARM) / (2 * _L1 * FOREARM)
    if not -1.0 <= cos_g <= 1.0:
        raise UnreachableError(f"tool point {tuple(np.round(pos, 3))} with pitch {pitch:.2f} is out of reach")
    gamma = math.acos(cos_g)  # forearm angle relative to the upper arm, elbow up
    # Direction of the wrist point below horizontal, and of the upper arm.
    phi = math.atan2(-wz, wr)
    a1 = phi - math.atan2(FOREARM * math.sin(gamma), _L1 + FOREARM * math.cos(gamma))
    shoulder = a1 + _UPPER_ARM_ANGLE
    a2 = a1 + gamma
    elbow = a2 - shoulder
    wrist = pitch - a2
    return np.array([waist, shoulder, elbow, wrist])


def inverse_pointing_down(pos: np.ndarray, min_pitch: float = 0.9) -> np.ndarray:
    """Like `inverse` with the fingers straight down, or tilted outward as little as reach needs.

    The pitch starts at pi/2 and drops in steps of 0.02 rad until `pos` is reachable.

    Args:
        min_pitch: the lowest pitch below horizontal (rad) to try.

    Raises:
        UnreachableError: no pitch down to `min_pitch` reaches `pos`.
    """
    pitch = math.pi / 2
    while True:
        try:
            return inverse(pos, pitch)
        except UnreachableError:
            pitch -= 0.02
            if pitch < min_pitch:
                raise
