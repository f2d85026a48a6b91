"""Rotations worked out by hand for the tests' expected values (independent of the core's
transforms, so a test can catch a wrong convention there)."""

from __future__ import annotations

import math


def rx(p, deg):
    """Right-handed rotation about x: y goes toward z."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    x, y, z = p
    return (x, y * c - z * s, y * s + z * c)


def ry(p, deg):
    """Right-handed rotation about y: z goes toward x (and x toward -z)."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    x, y, z = p
    return (x * c + z * s, y, -x * s + z * c)


def rz(p, deg):
    """Right-handed rotation about z: x goes toward y."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    x, y, z = p
    return (x * c - y * s, x * s + y * c, z)
