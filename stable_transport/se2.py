"""Planar rigid motions: the closed-form SE(2) exponential of a body twist, pose algebra.

A pose ``(x, y, theta)`` places a frame on the floor. A body twist ``xi = (vx, vy, w)`` held
for time t displaces the frame by ``exp(t xi) = (dx, dy, w t)`` with
``(dx, dy) = t [[S, -C], [C, S]] (vx, vy)``, ``S = sin(a)/a``, ``C = (1 - cos a)/a``, a = w t
(exact translation at a = 0).

A point p of the frame lands on the floor at ``(x, y) + R(theta) p`` (:func:`apply`).

>>> exp([1.0, 0.0, 0.0], 2.0)
array([2., 0., 0.])
>>> apply([1.0, 2.0, np.pi / 2], [[1.0, 0.0]]).round(12)
array([[1., 3.]])
"""

from __future__ import annotations

import numpy as np


def sc(a):
    """S = sin(a)/a and C = (1 - cos a)/a, stable at a = 0 (np.sinc)."""
    return np.sinc(a / np.pi), np.sin(a / 2) * np.sinc(a / (2 * np.pi))


def exp(twist, t) -> np.ndarray:
    """Displacement ``exp(t xi)`` (..., 3) of body twists (..., 3) held for times t."""
    twist = np.asarray(twist, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    v, a = twist[..., :2] * t, (twist[..., 2:3] * t)[..., 0]
    s, c = sc(a)
    return np.stack([s * v[..., 0] - c * v[..., 1], c * v[..., 0] + s * v[..., 1], a], axis=-1)


def compose(pose, delta) -> np.ndarray:
    """``pose o delta`` for planar poses (x, y, theta), broadcasting."""
    pose, delta = np.asarray(pose, dtype=float), np.asarray(delta, dtype=float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack([pose[..., 0] + c * delta[..., 0] - s * delta[..., 1],
                     pose[..., 1] + s * delta[..., 0] + c * delta[..., 1],
                     pose[..., 2] + delta[..., 2]], axis=-1)


def apply(pose, points) -> np.ndarray:
    """Points (k, 2) of a frame placed at poses (..., 3): ``(x, y) + R(theta) p``, (..., k, 2)."""
    pose, p = np.asarray(pose, dtype=float), np.asarray(points, dtype=float)
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    x, y = p[:, 0], p[:, 1]
    return np.stack([pose[..., 0:1] + c * x - s * y, pose[..., 1:2] + s * x + c * y], axis=-1)


def relative(pose, other) -> np.ndarray:
    """``inv(pose) o other``: ``other`` expressed in the frame ``pose`` (angle wrapped)."""
    pose, other = np.asarray(pose, dtype=float), np.asarray(other, dtype=float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    dx, dy = other[..., 0] - pose[..., 0], other[..., 1] - pose[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap(other[..., 2] - pose[..., 2])],
                    axis=-1)


def wrap(a) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi
