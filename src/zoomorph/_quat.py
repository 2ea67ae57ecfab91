"""Rotation matrices to quaternions (docs/conventions.md: x, y, z, w; w >= 0)."""

from __future__ import annotations

import numpy as np


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` scalar-last (x, y, z, w) from rotation matrices ``(..., 3, 3)``,
    with w >= 0 (one hemisphere, so exports are deterministic).

    Shepperd's method, vectorised: each quaternion is computed from the largest of its four
    components (numerically safe for every rotation).
    """
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    k = np.stack([tr, m00, m11, m22], -1).argmax(-1)[..., None]
    s21, s02, s10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    a01, a02, a12 = R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1]
    w = np.sqrt(np.maximum(1 + tr, 0.0)) / 2
    x = np.sqrt(np.maximum(1 + m00 - m11 - m22, 0.0)) / 2
    y = np.sqrt(np.maximum(1 - m00 + m11 - m22, 0.0)) / 2
    z = np.sqrt(np.maximum(1 - m00 - m11 + m22, 0.0)) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.select(
            [k == 0, k == 1, k == 2],
            [np.stack([s21 / (4 * w), s02 / (4 * w), s10 / (4 * w), w], -1),
             np.stack([x, a01 / (4 * x), a02 / (4 * x), s21 / (4 * x)], -1),
             np.stack([a01 / (4 * y), y, a12 / (4 * y), s02 / (4 * y)], -1)],
            np.stack([a02 / (4 * z), a12 / (4 * z), z, s10 / (4 * z)], -1))
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def quat_chain(q_local: np.ndarray, parents) -> np.ndarray:
    """World quaternions ``(..., J, 4)`` (x, y, z, w; w >= 0) from local ones ``(..., J, 4)``:
    each joint's parent's world rotation times its own (``parents[j] < j``, -1 for a root)."""
    q_local = np.asarray(q_local, dtype=float)
    out = np.empty_like(q_local)
    for j, p in enumerate(parents):
        if p < 0:
            out[..., j, :] = q_local[..., j, :]
            continue
        a, b = out[..., p, :], q_local[..., j, :]
        ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
        bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
        out[..., j, 0] = aw * bx + ax * bw + ay * bz - az * by
        out[..., j, 1] = aw * by - ax * bz + ay * bw + az * bx
        out[..., j, 2] = aw * bz + ax * by - ay * bx + az * bw
        out[..., j, 3] = aw * bw - ax * bx - ay * by - az * bz
    return np.where(out[..., 3:4] < 0, -out, out)
