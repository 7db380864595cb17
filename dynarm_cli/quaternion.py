"""Quaternions ``[x, y, z, w]`` (ROS / Foxglove order) on numpy arrays, broadcasting over leading
axes: the one implementation the TF writer, the TF reader and the animation share."""

from __future__ import annotations

import numpy as np

__all__ = ["quat_multiply", "quat_rotate"]


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of ``(..., 4)`` quaternions ``[x, y, z, w]`` (broadcasting)."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``(..., 3)`` vectors rotated by ``(..., 4)`` unit quaternions ``[x, y, z, w]``."""
    quat = np.asarray(quat, dtype=np.float64)
    u, w = quat[..., :3], quat[..., 3:]
    t = 2.0 * np.cross(u, v)
    return np.asarray(v + w * t + np.cross(u, t), dtype=np.float64)
