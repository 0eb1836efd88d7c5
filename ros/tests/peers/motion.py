"""The plate motion the lockstep peers command: a vertical sine about the plate's rest pose,
0.5 mm at 50 Hz, so the bed is pressed and released within the test's windows."""

import math

Z0, AMP, FREQ = -0.005, 0.0005, 50.0
X0 = Y0 = 0.025


def command(window, h):
    """Pose (x, y, z) and velocity (vx, vy, vz) of the plate for the window starting at
    window * h."""
    t = window * h
    w = 2.0 * math.pi * FREQ
    z = Z0 + AMP * math.sin(w * t)
    vz = AMP * w * math.cos(w * t)
    return (X0, Y0, z), (0.0, 0.0, vz)
