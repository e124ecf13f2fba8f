"""Shortest forward paths between two poses with a minimum turning radius (Dubins curves).

An Ackermann rover cannot turn on the spot or reverse in a mission, so turning around, or
setting off in another direction than the rover faces, takes a curve. Dubins (1957)
showed the shortest such curve is one of six words of arcs (L, R) and straight lines (S):
LSL, RSR, LSR, RSL, RLR, LRL. The formulas follow Shkel and Lumelsky (2001). No
maintained Python package provides them (``dubins`` on PyPI is a 2017 Cython build), so
the few lines are here.

Poses are ``(north, east, heading)`` with heading a bearing in radians (0 north, pi / 2
east); a left turn decreases the bearing.

Examples
--------
A rover facing north turns round to come back 3 m further east:

>>> curve = shortest((0.0, 0.0, 0.0), (0.0, 3.0, 3.14159265), radius=1.0)
>>> curve.word, round(curve.length, 2)
('RSR', 4.14)
>>> [round(float(v), 2) for v in curve.sample(0.5)[-1]]
[0.0, 3.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Curve", "Pose", "shortest", "words"]

Pose = tuple[float, float, float]
_TAU = 2 * math.pi


def _mod(a: float) -> float:
    return a % _TAU


@dataclass(frozen=True)
class Curve:
    """A Dubins curve: three segment lengths (radians for arcs, radius units for S)."""

    start: Pose
    radius: float
    word: str
    segments: tuple[float, float, float]

    @property
    def length(self) -> float:
        return self.radius * sum(self.segments)

    def sample(self, spacing: float) -> NDArray[np.float64]:
        """``(k, 2)`` points (north, east) about every ``spacing`` metres, ends included."""
        n, e, h = self.start
        out = [np.array([[n, e]])]
        r = self.radius
        for kind, seg in zip(self.word, self.segments, strict=True):
            if seg <= 1e-12:
                continue
            steps = max(int(math.ceil(seg * r / spacing)), 1)
            u = np.arange(1, steps + 1) * (seg / steps)
            if kind == "S":
                d = u * r
                out.append(np.stack([n + d * math.cos(h), e + d * math.sin(h)], axis=1))
            else:
                sign = 1.0 if kind == "R" else -1.0
                cn, ce = n - sign * r * math.sin(h), e + sign * r * math.cos(h)
                h2 = h + sign * u
                out.append(
                    np.stack([cn + sign * r * np.sin(h2), ce - sign * r * np.cos(h2)], axis=1)
                )
            n, e, h = _advance((n, e, h), kind, seg, r)
        return np.vstack(out)

    def polygon(self, max_turn: float = math.pi / 3) -> NDArray[np.float64]:
        """``(k, 2)`` corners of a polyline around the curve, turning at most ``max_turn``
        at each corner: every arc is replaced by its tangent polygon.

        A PX4 rover follows a few corners (it cuts each inside its acceptance radius, so
        it drives between the polygon and the arc) far better than many close waypoints
        along an arc, which it overshoots and circles back to.
        """
        n, e, h = self.start
        out = [(n, e)]
        for kind, seg in zip(self.word, self.segments, strict=True):
            if seg <= 1e-9:
                continue
            if kind == "S":
                n, e, h = _advance((n, e, h), "S", seg, self.radius)
                out.append((n, e))
                continue
            steps = max(int(math.ceil(seg / max_turn - 1e-9)), 1)
            turn = seg / steps
            half = self.radius * math.tan(turn / 2)
            sign = 1.0 if kind == "R" else -1.0
            for _ in range(steps):
                # Out along the tangent, turn at the corner, and on to the next tangent point.
                n, e = n + half * math.cos(h), e + half * math.sin(h)
                out.append((n, e))
                h += sign * turn
                n, e = n + half * math.cos(h), e + half * math.sin(h)
            out.append((n, e))
        pts = np.array(out)
        keep = [0]
        for k in range(1, len(pts)):
            if np.hypot(*(pts[k] - pts[keep[-1]])) > 1e-6:
                keep.append(k)
        pts = pts[keep]
        # Where an arc meets a straight the polyline runs straight on: no corner there.
        # (A waypoint just past a corner is one PX4 may miss: cutting the corner inside
        # its acceptance radius, it passes such a point wide.)
        legs: NDArray[np.float64] = np.diff(pts, axis=0)
        before, after = legs[:-1], legs[1:]
        cross = before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]
        size = np.hypot(before[:, 0], before[:, 1]) * np.hypot(after[:, 0], after[:, 1])
        corner = (np.abs(cross) > 1e-6 * size) | ((before * after).sum(axis=1) < 0)
        return np.vstack([pts[:1], pts[1:-1][corner], pts[-1:]]) if len(pts) > 2 else pts

    def at(self, distance: float) -> Pose:
        """The pose ``distance`` metres along the curve."""
        n, e, h = self.start
        left = distance / self.radius
        for kind, seg in zip(self.word, self.segments, strict=True):
            step = min(left, seg)
            n, e, h = _advance((n, e, h), kind, step, self.radius)
            left -= step
            if left <= 0:
                break
        return n, e, h


def _advance(pose: Pose, kind: str, amount: float, radius: float) -> Pose:
    n, e, h = pose
    if kind == "S":
        d = amount * radius
        return n + d * math.cos(h), e + d * math.sin(h), h
    sign = 1.0 if kind == "R" else -1.0
    # Centre of the turning circle, then rotate about it.
    cn, ce = n + sign * radius * -math.sin(h), e + sign * radius * math.cos(h)
    h2 = h + sign * amount
    return cn + sign * radius * math.sin(h2), ce - sign * radius * math.cos(h2), h2


def words(start: Pose, end: Pose, radius: float) -> list[Curve]:
    """Every feasible Dubins word from ``start`` to ``end``, shortest first."""

    # Work in a frame where x is east, y is north and angles run anticlockwise from x.
    def math_angle(bearing: float) -> float:
        return _mod(math.pi / 2 - bearing)

    dx, dy = (end[1] - start[1]) / radius, (end[0] - start[0]) / radius
    d = math.hypot(dx, dy)
    theta = _mod(math.atan2(dy, dx)) if d > 1e-12 else 0.0
    a = _mod(math_angle(start[2]) - theta)
    b = _mod(math_angle(end[2]) - theta)
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    found: list[Curve] = []

    def add(word: str, t: float, p: float, q: float) -> None:
        # In the anticlockwise frame "L" turns anticlockwise, which is a left turn.
        found.append(Curve(start, radius, word, (t, p, q)))

    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:  # LSL
        tmp = math.atan2(cb - ca, d + sa - sb)
        add("LSL", _mod(-a + tmp), math.sqrt(p2), _mod(b - tmp))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:  # RSR
        tmp = math.atan2(ca - cb, d - sa + sb)
        add("RSR", _mod(a - tmp), math.sqrt(p2), _mod(-b + tmp))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:  # LSR
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        add("LSR", _mod(-a + tmp), p, _mod(-_mod(b) + tmp))
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:  # RSL
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        add("RSL", _mod(a - tmp), p, _mod(b - tmp))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:  # RLR
        p = _mod(_TAU - math.acos(tmp))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        add("RLR", t, p, _mod(a - b - t + p))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(tmp) <= 1:  # LRL
        p = _mod(_TAU - math.acos(tmp))
        t = _mod(-a - math.atan2(ca - cb, d + sa - sb) + p / 2)
        add("LRL", t, p, _mod(_mod(b) - a - t + p))
    return sorted(found, key=lambda c: c.length)


def shortest(start: Pose, end: Pose, radius: float) -> Curve:
    """The shortest Dubins curve from ``start`` to ``end``."""
    return words(start, end, radius)[0]
