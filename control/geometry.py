"""Support-polygon geometry in the ground plane (2-D, metres).

Polygons here have at most a handful of vertices (two rectangular soles), so the functions use
plain Python floats: several times faster than numpy at this size, which matters at 100 Hz.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of (N, 2) points [m]."""
    pts = hull_points(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist()))
    return np.array(pts, dtype=float).reshape(-1, 2)


def hull_points(points: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """:func:`convex_hull` on plain ``(x, y)`` tuples [m]: the CCW hull, starting at the
    lexicographically smallest point (duplicates removed)."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts
    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def signed_margin(point: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance [m] of a 2-D point to a CCW convex polygon's edges (positive inside).

    Inside: distance to the nearest edge line; outside: minus the Euclidean distance to the
    polygon.
    """
    px, py = float(point[0]), float(point[1])
    poly = polygon.tolist() if isinstance(polygon, np.ndarray) else list(polygon)
    n = len(poly)
    if n == 0:
        return -math.inf
    hypot = math.hypot
    inside = math.inf
    is_in = True
    edges = []
    ax, ay = poly[-1]
    for bx, by in poly:  # edge i -> i+1, starting with the closing edge (same set of edges)
        ex, ey = bx - ax, by - ay
        ln = hypot(ex, ey)
        if ln >= 1e-12:
            d = ((px - ax) * (-ey) + (py - ay) * ex) / ln  # inward normal (-ey, ex)
            if d < 0:
                is_in = False
            if d < inside:
                inside = d
            edges.append((ax, ay, ex, ey, ln))
        ax, ay = bx, by
    if is_in:
        return float(inside)
    # outside: minus the distance to the nearest edge segment (only needed here)
    outside = math.inf
    for ax, ay, ex, ey, ln in edges:
        t = min(max(((px - ax) * ex + (py - ay) * ey) / (ln * ln), 0.0), 1.0)
        dist = hypot(ax + t * ex - px, ay + t * ey - py)
        if dist < outside:
            outside = dist
    return -float(outside)


def foot_corners(center: np.ndarray, yaw: float, half_length: float, half_width: float
                 ) -> np.ndarray:
    """Four ground-plane corners (4, 2) [m] of a rectangular sole, CCW."""
    c, s = math.cos(yaw), math.sin(yaw)
    cx, cy = float(center[0]), float(center[1])
    out = []
    for lx, ly in ((half_length, half_width), (-half_length, half_width),
                   (-half_length, -half_width), (half_length, -half_width)):
        out.append((cx + c * lx - s * ly, cy + s * lx + c * ly))
    return np.array(out)
