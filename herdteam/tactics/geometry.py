"""Plane vectors on the grid (x east, y south): unit vectors, rotations, perpendiculars."""

from __future__ import annotations

from herdteam import numerics

Vec = tuple[float, float]


def unit(x: float, y: float) -> Vec:
    """(x, y) scaled to length 1; (0, 0) stays (0, 0)."""
    n = numerics.hypot(x, y)
    return (x / n, y / n) if n > 1e-9 else (0.0, 0.0)


def rotate(v: Vec, degrees: float) -> Vec:
    """``v`` turned by ``degrees`` (positive: from +x towards +y)."""
    return numerics.rotate(v, degrees)


def perpendicular(v: Vec) -> Vec:
    """``v`` turned by 90 degrees."""
    return (-v[1], v[0])


def clamp_cell(p: Vec, width: int, height: int) -> tuple[int, int]:
    """The grid cell nearest ``p``."""
    x, y = numerics.nearest_int(p[0]), numerics.nearest_int(p[1])
    return (min(max(x, 0), width - 1), min(max(y, 0), height - 1))


def clamp_point(p: Vec, width: int, height: int) -> Vec:
    """``p`` moved inside the grid's bounds."""
    return (min(max(p[0], 0.0), width - 1.0), min(max(p[1], 0.0), height - 1.0))
