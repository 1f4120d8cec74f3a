"""Support-polygon geometry in the ground plane (2-D, metres), and the measured robot turned
into the plan's heading (:func:`in_plan_heading`).

Polygons here have at most a handful of vertices (two rectangular soles), so the functions use
plain Python floats: several times faster than numpy at this size, which matters at 100 Hz.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
from mimetic_control.measurement import Measurement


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


def nearest_in_polygon(point: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """The point of a CCW convex polygon (N, 2) [m] nearest to ``point`` (itself if inside)."""
    pt = np.asarray(point, dtype=float)
    if signed_margin(pt, polygon) >= 0.0:
        return pt.copy()
    a, e = polygon, np.roll(polygon, -1, axis=0) - polygon  # edges a -> a + e
    s = np.clip(((pt - a) * e).sum(axis=1) / np.maximum((e * e).sum(axis=1), 1e-18), 0.0, 1.0)
    c = a + s[:, None] * e
    return c[int(np.argmin(((c - pt) ** 2).sum(axis=1)))].copy()


def nearest_point(x: float, y: float, polygon: list[tuple[float, float]]
                  ) -> tuple[float, float]:
    """:func:`nearest_in_polygon` in plain floats: the point of a CCW convex polygon
    (``(x, y)`` vertices [m]) nearest to ``(x, y)`` [m]."""
    if signed_margin((x, y), polygon) >= 0.0:
        return x, y
    best, bx, by = math.inf, x, y
    ax, ay = polygon[-1]
    for qx, qy in polygon:
        ex, ey = qx - ax, qy - ay
        ee = ex * ex + ey * ey
        t = 0.0 if ee < 1e-18 else min(max(((x - ax) * ex + (y - ay) * ey) / ee, 0.0), 1.0)
        cx, cy = ax + t * ex, ay + t * ey
        d = (cx - x) ** 2 + (cy - y) ** 2
        if d < best:
            best, bx, by = d, cx, cy
        ax, ay = qx, qy
    return bx, by


def reach_region(normals: np.ndarray, limits: np.ndarray,
                 box: tuple[float, float, float, float]) -> list[tuple[float, float]]:
    """The box ``(x_lo, x_hi, y_lo, y_hi)`` [m] cut by the half-planes ``normals[i] . p <=
    limits[i]`` ((K, 2), (K,)): a CCW convex polygon (``(x, y)`` vertices [m]).

    Raises:
        ValueError: nothing is left.
    """
    x0, x1, y0, y1 = box
    pts = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], dtype=float)
    for (nx, ny), h in zip(np.asarray(normals, dtype=float).tolist(),
                           np.asarray(limits, dtype=float).tolist(), strict=True):
        pts = clip_half_plane(pts, nx, ny, h)
    if len(pts) < 3:
        raise ValueError(f"the half-planes {normals.tolist()} <= {limits.tolist()} leave "
                         f"nothing of the box {box}")
    return [(float(a), float(b)) for a, b in convex_hull(pts)]


def clip_half_plane(polygon: np.ndarray, nx: float, ny: float, h: float) -> np.ndarray:
    """The part (M, 2) [m] of a convex polygon (N, 2) (vertices in order) where
    ``nx x + ny y <= h`` (one Sutherland-Hodgman pass; may be empty)."""
    pts = np.asarray(polygon, dtype=float).reshape(-1, 2).tolist()
    out: list[list[float]] = []
    for i, a in enumerate(pts):
        b = pts[(i + 1) % len(pts)]
        fa, fb = nx * a[0] + ny * a[1] - h, nx * b[0] + ny * b[1] - h
        if fa <= 0.0:
            out.append(a)
        if fa * fb < 0.0:
            r = fa / (fa - fb)
            out.append([a[0] + r * (b[0] - a[0]), a[1] + r * (b[1] - a[1])])
    return np.array(out, dtype=float).reshape(-1, 2)


def predict_capture_point(xi: np.ndarray, polygon: np.ndarray, omega: float, horizon_s: float,
                          cop_fraction: float = 1.0) -> np.ndarray:
    """Capture point (2,) [m] after ``horizon_s`` [s] of LIP dynamics with the CoP held
    ``cop_fraction`` of the way from the polygon's centroid to its point nearest ``xi``."""
    c = polygon.mean(axis=0)
    p = c + cop_fraction * (nearest_in_polygon(xi, polygon) - c)
    return p + (np.asarray(xi, dtype=float) - p) * math.exp(omega * horizon_s)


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


def yaw_of(R: np.ndarray) -> float:
    """Heading [rad] of a rotation (3, 3) or pose (4, 4): the angle of its x axis in the
    ground plane."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


def heading_offset(meas: Measurement, planned: Mapping[str, np.ndarray],
                   sides: tuple[str, ...]) -> float:
    """Planned minus measured heading [rad] of the support feet ``sides`` (their circular
    mean; ``planned``: side -> planned foot pose (4, 4); measured from ``meas.foot_rot``)."""
    sx = sy = 0.0
    for side in sides:
        d = yaw_of(planned[side]) - yaw_of(meas.foot_rot[side])
        sx += math.cos(d)
        sy += math.sin(d)
    return math.atan2(sy, sx) if sx or sy else 0.0


#: a support foot is flat (its heading well defined, not a pivot on a toe or an edge) when its
#: sole normal is within this of the vertical [rad]
FLAT_FOOT_TILT_RAD = math.radians(3.0)


class PlanHeading:
    """Turns every measurement into the plan's heading (:func:`in_plan_heading`), with the
    heading offset measured only while the support feet are flat (tilted less than
    :data:`FLAT_FOOT_TILT_RAD`) and held otherwise.

    The offset that matters is the slow one -- each kick of a fight yaws the robot a few
    degrees about its flat stance foot. A pushed robot pivots on a toe or a sole edge, and its
    feet twist back and forth by up to 10 deg within 0.1 s; following that would turn the
    measured CoM to and fro about the feet (about 1 cm) in the middle of a recovery.
    ``offset`` [rad]: the planned minus the measured heading last measured (0 after reset)."""

    def __init__(self) -> None:
        self.offset = 0.0
        self._cos_flat = math.cos(FLAT_FOOT_TILT_RAD)

    def reset(self) -> None:
        """Offset 0 (the plan and the robot start aligned)."""
        self.offset = 0.0

    def turn(self, meas: Measurement, planned: Mapping[str, np.ndarray],
             sides: tuple[str, ...]) -> Measurement:
        """``meas`` turned into the plan's heading (see the class docstring); ``planned``:
        side -> planned foot pose (4, 4) of the support feet ``sides``."""
        rot = meas.foot_rot
        if all(s in rot and float(rot[s][2, 2]) >= self._cos_flat for s in sides):
            self.offset = heading_offset(meas, planned, sides)
        return in_plan_heading(meas, self.offset, sides)


def in_plan_heading(meas: Measurement, offset: float, sides: tuple[str, ...]) -> Measurement:
    """The measurement turned by ``offset`` [rad] (:func:`heading_offset`: the planned minus
    the measured heading of the support feet) about the vertical through the measured
    support feet ``sides``' centre, so that the measured support feet point where the planned
    ones do (a new :class:`Measurement`; the input is left alone; the same object for an
    offset of 0 or a support foot not measured).

    The robot turns during a fight -- each kick yaws it a few degrees about its stance foot,
    about 55 deg after 26 s of the counter fight of seed 2 -- while the plan keeps its own
    heading. Whatever compares a measured offset (CoM and capture point from the feet, the
    trunk's tilt) with a planned one must first turn it into the plan's heading: translated
    only, a capture point beside the stance foot swings behind the heel (that fight's false
    stepping trigger), and the tilt feedback mixes roll into pitch (40 deg were enough to
    topple a kick). Positions (base, CoM, feet), velocities, the CoP and the rotations turn;
    joint angles, forces and the tilt angle do not change. Turning about the feet (not the
    world's origin) keeps the turned positions near the measured ones: a changing offset
    does not show up as a velocity of the CoM far from the origin."""
    d = float(offset)
    if d == 0.0 or any(s not in meas.foot_pos for s in sides):
        return meas
    c, s = math.cos(d), math.sin(d)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    k = 1.0 / len(sides)
    ox = k * sum(float(meas.foot_pos[side][0]) for side in sides)
    oy = k * sum(float(meas.foot_pos[side][1]) for side in sides)

    def turn(v: np.ndarray) -> np.ndarray:  # a position, about (ox, oy)
        x, y, z = v.tolist()
        x, y = x - ox, y - oy
        return np.array([ox + c * x - s * y, oy + s * x + c * y, z])

    w, x, y, z = meas.base_quat.tolist()
    hw, hz = math.cos(0.5 * d), math.sin(0.5 * d)  # (hw, 0, 0, hz) * (w, x, y, z), wxyz
    vx, vy, vz = meas.com_vel.tolist()
    cx, cy = meas.cop.tolist()
    out = object.__new__(Measurement)  # a shallow copy: turned fields new, the rest shared
    out.__dict__.update(meas.__dict__)
    out.base_pos = turn(meas.base_pos)
    out.base_quat = np.array([hw * w - hz * z, hw * x - hz * y, hw * y + hz * x, hw * z + hz * w])
    out.base_rot = rz @ meas.base_rot
    out.com = turn(meas.com)
    out.com_vel = np.array([c * vx - s * vy, s * vx + c * vy, vz])
    cx, cy = cx - ox, cy - oy
    out.cop = np.array([ox + c * cx - s * cy, oy + s * cx + c * cy])
    out.foot_pos = {key: turn(v) for key, v in meas.foot_pos.items()}
    out.foot_rot = {key: rz @ v for key, v in meas.foot_rot.items()}
    return out
