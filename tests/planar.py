"""Closed-form planar geometry of the paper's two tasks, written from the paper (docs/paper.md)
alone (not from rrcc.env.mjcf), so that tests can check MuJoCo's model against it."""

from __future__ import annotations

import math

import numpy as np

ROOT = np.array([0.75, 0.5])
ARM_LENGTH = 0.6
RADIUS = 0.01  # capsule radius of the links and of the rod
ROD_LENGTH = 0.4

# docs/paper.md, task 2 (arm) and task 1 (rod), as printed there.
ARM_OBSTACLES = {
    "obstacle_1": [(0.8, 0.0), (0.8, 0.2), (1.0, 0.3), (1.0, 0.0)],
    "obstacle_2": [(0.0, 0.45), (0.55, 0.45), (0.55, 0.55), (0.0, 0.55)],
}
ARM_GOAL = ((0.3, 0.8), (0.5, 0.9))
ROD_OBSTACLES = {
    "obstacle_1": [(1.0, 0.1), (0.5, 0.4), (1.0, 0.4)],
    "obstacle_2": [(0.4, 0.0), (0.5, 0.25), (0.8, 0.0)],
    "obstacle_3": [(0.0, 0.5), (0.25, 0.35), (0.25, 0.3), (0.0, 0.1)],
    "obstacle_4": [(0.0, 1.0), (0.3, 0.8), (0.35, 0.55), (0.0, 0.9)],
}
ROD_GOAL = ((0.8, 0.6), (0.9, 0.7))


def arm_points(q: np.ndarray) -> np.ndarray:
    """Joint positions and tip, shape (N + 1, 2), of the planar arm with relative angles q."""
    q = np.asarray(q, dtype=np.float64)
    phi = np.cumsum(q)
    steps = (ARM_LENGTH / q.size) * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return np.vstack([ROOT, ROOT + np.cumsum(steps, axis=0)])


def rod_points(x: float, y: float, theta: float) -> np.ndarray:
    """The rod's two end points, shape (2, 2)."""
    half = 0.5 * ROD_LENGTH * np.array([math.cos(theta), math.sin(theta)])
    return np.array([[x, y] - half, [x, y] + half])


def segment_distance(p0, p1, q0, q1) -> float:
    """Distance between the 2-D segments p0-p1 and q0-q1 (0 if they cross)."""
    p0, p1, q0, q1 = (np.asarray(v, dtype=np.float64) for v in (p0, p1, q0, q1))
    if _cross(p0, p1, q0, q1):
        return 0.0
    return min(
        _point_segment(p0, q0, q1), _point_segment(p1, q0, q1), _point_segment(q0, p0, p1), _point_segment(q1, p0, p1)
    )


def segment_polygon_distance(p0, p1, polygon) -> float:
    """Distance between a segment and a convex polygon (0 if they overlap)."""
    poly = np.asarray(polygon, dtype=np.float64)
    if _inside(p0, poly) or _inside(p1, poly):
        return 0.0
    return min(segment_distance(p0, p1, a, b) for a, b in zip(poly, np.roll(poly, -1, axis=0)))


def wall_distance(points: np.ndarray) -> float:
    """Distance from a chain of points (all inside the unit square) to its border."""
    points = np.asarray(points)
    return float(np.min(np.minimum(points, 1.0 - points)))


def link_radius(links: int) -> float:
    """The arm's capsule radius: RADIUS, thinner for links shorter than 4 radii (arm16, arm32)."""
    return min(RADIUS, ARM_LENGTH / links / 4)


def chain_clearance(points: np.ndarray, obstacles: dict, radius: float = RADIUS) -> float:
    """Smallest gap between the capsules along the chain and the obstacles or walls
    (negative: they overlap)."""
    gaps = [wall_distance(points)]
    for polygon in obstacles.values():
        gaps += [segment_polygon_distance(a, b, polygon) for a, b in zip(points[:-1], points[1:])]
    return min(gaps) - radius


def self_clearance(points: np.ndarray, radius: float = RADIUS) -> float:
    """Smallest gap between the capsules of two non-adjacent links (negative: overlap)."""
    n = len(points) - 1
    gaps = [
        segment_distance(points[i], points[i + 1], points[j], points[j + 1]) for i in range(n) for j in range(i + 2, n)
    ]
    return min(gaps) - 2 * radius if gaps else math.inf


def in_box(point, box) -> bool:
    (x0, y0), (x1, y1) = box
    return x0 <= point[0] <= x1 and y0 <= point[1] <= y1


def goal_configuration(n: int) -> np.ndarray:
    """Relative angles of an n-link arm whose tip is at (0.4, 0.85), the goal's centre:
    the first half of the links straight, the second half straight, bent between."""
    k = n // 2
    a, b = ARM_LENGTH * k / n, ARM_LENGTH * (n - k) / n
    offset = np.array([0.4, 0.85]) - ROOT
    d = float(np.hypot(*offset))
    # Law of cosines: the first half leaves the root at this angle off the root-target line.
    alpha = math.atan2(offset[1], offset[0]) - math.acos((a * a + d * d - b * b) / (2 * a * d))
    elbow = ROOT + a * np.array([math.cos(alpha), math.sin(alpha)])
    beta = math.atan2(*(np.array([0.4, 0.85]) - elbow)[::-1])
    q = np.zeros(n)
    q[0], q[k] = alpha, beta - alpha
    return q


def _point_segment(p, a, b) -> float:
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.hypot(*(a + t * ab - p)))


def _cross(p0, p1, q0, q1) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    return (orient(p0, p1, q0) * orient(p0, p1, q1) < 0) and (orient(q0, q1, p0) * orient(q0, q1, p1) < 0)


def _inside(p, poly: np.ndarray) -> bool:
    p = np.asarray(p, dtype=np.float64)
    signs = [
        np.sign((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]))
        for a, b in zip(poly, np.roll(poly, -1, axis=0))
    ]
    return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)
