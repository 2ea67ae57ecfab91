"""Bone meshes of a skeleton in its rest pose (numpy only), skinned to the rig joints.

:func:`bone_mesh` turns a :class:`~zoomorph.skeleton.model.Skeleton` into one triangle mesh
in the look of the report's Figures 2 and 7:

* every bone of :data:`~zoomorph.skeleton.topology.RIG_BONES` (except the skull pair) as a
  smooth tapered shaft with rounded ends, 12 radial segments; the end diameters are the
  sizes at its two joints (:attr:`Skeleton.joint_sizes`), the shaft narrows a little in
  the middle (diaphysis) and the ends bulge into knobs (epiphyses);
* the skull as two shapes from the head joint: a rounded **cranium** toward ``brain`` and
  a taller-than-wide, tapering **face** toward ``snout``;
* a **rib cage**: :data:`N_RIBS` flat curved bands per side from the thoracic spine
  (``neck`` -> ``spine``) around the side of the chest down to the sternum;
* a **pelvis**: an iliac blade from the sacrum to each hip plus a bar between the hips.

Positions are rest-pose world coordinates in zoomorph's axes (metres, +x right, +y forward,
+z up; docs/conventions.md): the exporters convert them. Colours are sRGB (bone beige; the
right side, ``_r``, lighter, as the far side of Figure 7).

Skinning: a rigid bone's vertices all follow the joint whose rotation moves it, i.e. the
bone's *start* joint in the rig tree (the parent of the two, e.g. ``knee_l`` for the tibia,
``sacrum`` for the lumbar bone, ``pelvis`` for the pelvis). The ribs blend from the ``spine``
joint (top) to ``sternum_start`` (bottom). Weights are multiples of 2**-16 summing to
exactly 1; unused slots have joint 0 and weight 0 (what glTF validators want).

The whole mesh is built with a few batched numpy operations (about 10k vertices for an
animal, a few milliseconds); the same skeleton always gives identical arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zoomorph.skeleton.model import Skeleton
from zoomorph.skeleton.topology import JOINT, JOINT_PARENTS, JOINTS, RIG_BONES

#: Radial segments of every tube.
SEGMENTS = 12
#: Rib bands per side.
N_RIBS = 8
#: sRGB colours: bone beige (the plots' ``BONE_COLOR`` #e8dcc0) and the lighter right side.
BONE_RGB = (232 / 255, 220 / 255, 192 / 255)
LIGHT_RGB = (236 / 255, 234 / 255, 228 / 255)

_SKULL = ("cranium", "face")


@dataclass(frozen=True, eq=False)
class BoneMesh:
    """One skinned triangle mesh of a skeleton's bones in the rest pose.

    Attributes:
        positions: ``(V, 3)`` float32, rest-pose world positions (m), zoomorph axes.
        normals: ``(V, 3)`` float32, unit outward vertex normals.
        colors: ``(V, 4)`` float32, sRGB + alpha (1), in [0, 1].
        joints: ``(V, 4)`` uint16, indices into :data:`JOINTS` (0 where the weight is 0).
        weights: ``(V, 4)`` float32, skinning weights, each row sums to 1.
        indices: ``(T, 3)`` uint32, triangles, counter-clockwise seen from outside.
        parts: ``(name, first_triangle, n_triangles)`` for each shape (bone names of
            :data:`RIG_BONES`, ``rib_l_0`` ..., ``pelvis_bar``), in index order.
    """

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    indices: np.ndarray
    parts: tuple[tuple[str, int, int], ...] = ()

    @property
    def n_vertices(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.indices.shape[0])


# --------------------------------------------------------------------------- topology


def _tube_indices(n_rings: int, k: int) -> np.ndarray:
    """Triangles ``(T, 3)`` of one closed tube: vertex 0 = start pole, then ``n_rings``
    rings of ``k`` vertices, then the end pole. Rings run counter-clockwise about the tube
    direction, so these triangles face outward."""
    seg = np.arange(k)
    nxt = (seg + 1) % k
    ring = lambda i: 1 + i * k  # noqa: E731 - first vertex of ring i
    tris = [np.stack([np.zeros(k, int), ring(0) + nxt, ring(0) + seg], -1)]
    for i in range(n_rings - 1):
        a, b = ring(i) + seg, ring(i) + nxt
        c, d = ring(i + 1) + nxt, ring(i + 1) + seg
        tris += [np.stack([a, b, c], -1), np.stack([a, c, d], -1)]
    end = 1 + n_rings * k
    tris.append(np.stack([np.full(k, end), ring(n_rings - 1) + seg, ring(n_rings - 1) + nxt], -1))
    return np.concatenate(tris).astype(np.int64)


_TOPOLOGY: dict[tuple[int, int], np.ndarray] = {}


def _topology(n_rings: int, k: int) -> np.ndarray:
    key = (n_rings, k)
    if key not in _TOPOLOGY:
        _TOPOLOGY[key] = _tube_indices(n_rings, k)
    return _TOPOLOGY[key]


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def _frames(d: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors ``u, v (..., 3)`` perpendicular to the unit directions ``d`` with
    ``u x v = d``; ``u`` is ``ref`` made perpendicular (world z where ``ref`` is nearly
    parallel to ``d``)."""
    ref = np.broadcast_to(ref, d.shape)
    par = np.abs(np.sum(ref * d, -1, keepdims=True)) > 0.9
    ref = np.where(par, np.array([0.0, 0.0, 1.0]), ref)
    par = np.abs(np.sum(ref * d, -1, keepdims=True)) > 0.9
    ref = np.where(par, np.array([0.0, 1.0, 0.0]), ref)
    u = _unit(ref - np.sum(ref * d, -1, keepdims=True) * d)
    v = np.cross(d, u)
    return u, v


_ANG = 2 * np.pi * np.arange(SEGMENTS) / SEGMENTS
_COS, _SIN = np.cos(_ANG), np.sin(_ANG)


# --------------------------------------------------------------------------- shapes


@dataclass
class _Group:
    """A batch of ``B`` tubes with the same number of rings ``N``."""

    verts: np.ndarray  # (B, 2 + N*K, 3)
    joints: np.ndarray  # (B, 2 + N*K, 2) joint pair
    weights: np.ndarray  # (B, 2 + N*K) weight of the first joint
    light: np.ndarray  # (B,) bool: right side
    names: list[str]
    n_rings: int


def _revolve(a: np.ndarray, b: np.ndarray, ax: np.ndarray, rad: np.ndarray, ref: np.ndarray,
             scale: np.ndarray, pole: np.ndarray) -> np.ndarray:
    """Vertices ``(B, 2 + N*K, 3)`` of tapered tubes along ``a -> b`` (``(B, 3)``).

    ``ax (B, N)``: axial ring positions (m from ``a`` along the axis); ``rad (B, N)``: ring
    radii; ``ref (B, 3)``: direction of the cross-section's first axis; ``scale (B, 2)``:
    elliptic stretch of the two cross-section axes; ``pole (B, 2)``: axial positions of the
    start and end pole vertices.
    """
    d = _unit(b - a)
    u, v = _frames(d, ref)
    cu = u[:, None, :] * scale[:, 0, None, None]  # (B, 1, 3)
    cv = v[:, None, :] * scale[:, 1, None, None]
    circle = cu * _COS[None, :, None] + cv * _SIN[None, :, None]  # (B, K, 3)
    centres = a[:, None, :] + ax[..., None] * d[:, None, :]  # (B, N, 3)
    rings = centres[:, :, None, :] + rad[:, :, None, None] * circle[:, None, :, :]  # (B, N, K, 3)
    p0 = a + pole[:, 0:1] * d
    p1 = a + pole[:, 1:2] * d
    B = a.shape[0]
    return np.concatenate([p0[:, None], rings.reshape(B, -1, 3), p1[:, None]], axis=1)


def _bones(sk: Skeleton) -> _Group:
    """Long bones, spine segments, sternum, scapulae: tapered capsules."""
    P = sk.joint_positions
    S = sk.joint_sizes
    bones = [(n, JOINT[a], JOINT[b]) for n, a, b in RIG_BONES if n not in _SKULL and not n.startswith("pelvis")]
    names = [n for n, _, _ in bones]
    ia = np.array([a for _, a, _ in bones])
    ib = np.array([b for _, _, b in bones])
    a, b = P[ia], P[ib]
    L = np.linalg.norm(b - a, axis=-1)  # (B,)
    ra, rb = 0.5 * S[ia], 0.5 * S[ib]
    leaf = ~np.isin(np.arange(len(JOINTS)), [p for p in JOINT_PARENTS if p >= 0])
    # Knobs: the rounded end reaches 0.6 r beyond a joint, only 0.15 r beyond a leaf (toe
    # tips, fingertips, tail end, sternum end) so hooves do not sink into the ground.
    ca = 0.6 * ra * np.where(leaf[ia], 0.25, 1.0)
    cb = 0.6 * rb * np.where(leaf[ib], 0.25, 1.0)
    # Ring profile: 3 cap rings, 5 shaft rings (with a waist), 3 cap rings.
    th = np.radians([30.0, 60.0, 80.0])
    s = np.array([0.0, 0.15, 0.5, 0.85, 1.0])
    waist = 1.0 - 0.28 * np.sin(np.pi * s)
    ax = np.concatenate([
        -ca[:, None] * np.cos(th)[None],
        s[None] * L[:, None],
        L[:, None] + cb[:, None] * np.cos(th[::-1])[None],
    ], axis=1)
    rad = np.concatenate([
        ra[:, None] * np.sin(th)[None],
        ((1 - s)[None] * ra[:, None] + s[None] * rb[:, None]) * waist[None],
        rb[:, None] * np.sin(th[::-1])[None],
    ], axis=1)
    pole = np.stack([-ca, L + cb], -1)
    ref = np.array([1.0, 0.0, 0.0])
    scale = np.ones((len(bones), 2))
    # The scapula is a blade: wide fore-aft, thin across.
    for i, n in enumerate(names):
        if n.startswith("scapula"):
            scale[i] = (0.45, 1.5)
    verts = _revolve(a, b, ax, rad, np.broadcast_to(ref, a.shape), scale, pole)
    # Toes and fingers: lift the axis toward the tip by the tip radius (perpendicular to the
    # bone, toward world up), so the underside -- not the axis -- runs through the toe tip
    # that touches the ground, and the hoof or pad does not sink into it.
    d = _unit(b - a)
    up = _unit(np.array([0.0, 0.0, 1.0]) - d[:, 2:3] * d)
    axial = np.einsum("bvk,bk->bv", verts - a[:, None], d) / np.maximum(L, 1e-9)[:, None]
    frac = np.clip(axial, 0.0, 1.0)
    foot = np.array([n.startswith(("toe_", "finger_")) for n in names])
    lift = np.where(foot, 0.8 * rb, 0.0)[:, None] * frac  # (B, V)
    verts = verts + lift[..., None] * up[:, None, :]
    # A joint knob wider than the joint is high (an elephant's MCP 65 mm up with a 140 mm
    # knob) still reaches below the ground: the foot bones get a flat sole at z = 0.
    sole = np.array([n.startswith(("toe_", "finger_", "metatarsus_", "metacarpal_")) for n in names])
    verts[sole, :, 2] = np.maximum(verts[sole, :, 2], 0.0)
    drive = np.array([_driver(x, y) for _, x, y in bones])
    nv = verts.shape[1]
    joints = np.stack([np.repeat(drive[:, None], nv, 1), np.zeros((len(bones), nv), int)], -1)
    return _Group(verts, joints, np.ones((len(bones), nv)), np.array([n.endswith("_r") for n in names]),
                  names, ax.shape[1])


def _driver(a: int, b: int) -> int:
    """The rig joint whose rotation moves the bone between joints ``a`` and ``b``."""
    if JOINT_PARENTS[b] == a:
        return a
    if JOINT_PARENTS[a] == b:
        return b
    # Not parent and child (e.g. sacrum -> hip through the virtual pelvis joint): the
    # deeper joint's parent.
    return JOINT_PARENTS[b] if JOINT_PARENTS[b] >= 0 else a


def _skull_and_pelvis(sk: Skeleton) -> _Group:
    """Cranium, face, the two iliac blades and the bar between the hips."""
    P = sk.joint_positions
    S = sk.joint_sizes
    J = JOINT
    h = S[J["head"]]
    hip = S[J["hip_l"]]
    sac = S[J["sacrum"]]
    x = np.array([1.0, 0.0, 0.0])
    y = np.array([0.0, 1.0, 0.0])
    # Axial profile in fractions t of the length, radii relative to a reference radius.
    t = np.array([0.0, 0.12, 0.3, 0.5, 0.7, 0.88, 1.0])
    shapes = []  # (name, a, b, radii profile (7,), scale (2,), ref, joint, light, pole extents)
    # Cranium: a rounded braincase from just behind the head joint to the brain point.
    shapes.append(("cranium", P[J["head"]], P[J["brain"]], 0.55 * h * np.array([0.5, 0.85, 1.05, 1.15, 1.1, 0.9, 0.55]),
                   (1.0, 1.0), x, J["head"], False, (0.25, 0.3)))
    # Face: taller than wide, tapering to the snout.
    shapes.append(("face", P[J["head"]], P[J["snout"]], 0.5 * h * np.array([1.25, 1.35, 1.3, 1.15, 0.95, 0.75, 0.5]),
                   (0.7, 1.45), x, J["head"], False, (0.15, 0.12)))
    # Iliac blades: wide along the body (ref y), thin across.
    for side, light in (("l", False), ("r", True)):
        r0, r1 = 0.5 * sac, 0.5 * hip
        prof = (1 - t) * r0 * 1.1 + t * r1 * 0.8
        prof = prof * np.array([0.8, 1.0, 1.05, 1.0, 0.95, 0.95, 0.8])
        shapes.append((f"pelvis_{side}", P[J["sacrum"]], P[J[f"hip_{side}"]], prof, (1.4, 0.45), y,
                       J["pelvis"], light, (0.3, 0.3)))
    # Pubis/ischium: a bar between the hips, a little behind and below them.
    off = np.array([0.0, -0.45 * hip, -0.25 * hip])
    prof = 0.28 * hip * np.array([0.8, 1.0, 0.9, 0.8, 0.9, 1.0, 0.8])
    shapes.append(("pelvis_bar", P[J["hip_l"]] + off, P[J["hip_r"]] + off, prof, (1.6, 0.6), y, J["pelvis"],
                   False, (0.2, 0.2)))
    a = np.array([s[1] for s in shapes])
    b = np.array([s[2] for s in shapes])
    L = np.linalg.norm(b - a, axis=-1)
    ax = t[None] * L[:, None]
    rad = np.array([s[3] for s in shapes])
    pole = np.stack([-np.array([s[8][0] for s in shapes]) * rad[:, 0], L + np.array([s[8][1] for s in shapes]) * rad[:, -1]], -1)
    verts = _revolve(a, b, ax, rad, np.array([s[5] for s in shapes]), np.array([s[4] for s in shapes], float), pole)
    nv = verts.shape[1]
    jnt = np.array([s[6] for s in shapes])
    joints = np.stack([np.repeat(jnt[:, None], nv, 1), np.zeros((len(shapes), nv), int)], -1)
    return _Group(verts, joints, np.ones((len(shapes), nv)), np.array([s[7] for s in shapes]),
                  [s[0] for s in shapes], len(t))


def _ribs(sk: Skeleton, n_ribs: int = N_RIBS, n_points: int = 11) -> _Group:
    """Curved bands from the thoracic spine around the chest down to the sternum."""
    P = sk.joint_positions
    S = sk.joint_sizes
    J = JOINT
    neck, spine = P[J["neck"]], P[J["spine"]]
    st0, st1 = P[J["sternum_start"]], P[J["sternum_end"]]
    s = np.linspace(0.1, 0.9, n_ribs)  # along the thorax, front to back
    top = neck[None] + s[:, None] * (spine - neck)[None]
    # Tops sit a little below the vertebrae (on the bodies, not the spinous processes).
    top = top - np.array([0.0, 0.0, 0.25]) * S[J["spine"]]
    bottom = st0[None] + s[:, None] * (st1 - st0)[None]
    # The last (false) ribs stop short of the sternum, at the costal arch.
    lift = np.clip((s - 0.6) / 0.3, 0.0, 1.0) * 0.25
    bottom = bottom + lift[:, None] * (top - bottom)
    # Half width of the chest: the scapulae lie on it, inside the shoulder joints.
    half = max(abs(P[J["shoulder_l"], 0]) - 0.35 * S[J["shoulder_l"]], 0.6 * abs(P[J["scapula_end_l"], 0]), 1e-3)
    width = half * (0.72 + 0.28 * np.sin(np.pi * (0.15 + 0.75 * s)))  # (R,)
    phi = np.linspace(0.0, np.pi, n_points)
    centre = 0.5 * (top + bottom)
    hvec = 0.5 * (top - bottom)
    x = np.array([1.0, 0.0, 0.0])
    band_w = 0.42 * np.linalg.norm(spine - neck) / n_ribs  # fore-aft width of a band
    band_t = 0.3 * band_w
    groups = []
    for sign, side in ((-1.0, "l"), (1.0, "r")):  # left is -x
        # Path (R, Np, 3) and its tangent.
        path = (centre[:, None] + hvec[:, None] * np.cos(phi)[None, :, None]
                + sign * x * (width[:, None, None] * np.sin(phi)[None, :, None]))
        tang = np.gradient(path, axis=1)
        tang = _unit(tang)
        u, v = _frames(tang, np.array([0.0, 1.0, 0.0]))  # u: fore-aft, v: across the band
        taper = 1.0 - 0.3 * (phi / np.pi)[None, :]  # bands narrow toward the sternum
        ring = (path[:, :, None, :]
                + band_w * taper[..., None, None] * u[:, :, None, :] * _COS[None, None, :, None] * 0.5
                + band_t * taper[..., None, None] * v[:, :, None, :] * _SIN[None, None, :, None] * 0.5)
        R = ring.shape[0]
        p0 = path[:, 0] - tang[:, 0] * band_t
        p1 = path[:, -1] + tang[:, -1] * band_t
        verts = np.concatenate([p0[:, None], ring.reshape(R, -1, 3), p1[:, None]], 1)
        # Weights: spine at the top, sternum_start at the bottom.
        w_top = np.concatenate([[1.0], np.repeat(0.5 * (1 + np.cos(phi)), SEGMENTS), [0.0]])
        joints = np.empty((R, verts.shape[1], 2), int)
        joints[..., 0] = J["spine"]
        joints[..., 1] = J["sternum_start"]
        groups.append(_Group(verts, joints, np.broadcast_to(w_top, (R, verts.shape[1])).copy(),
                             np.full(R, side == "r"), [f"rib_{side}_{i}" for i in range(R)], n_points))
    return _Group(np.concatenate([g.verts for g in groups]), np.concatenate([g.joints for g in groups]),
                  np.concatenate([g.weights for g in groups]), np.concatenate([g.light for g in groups]),
                  groups[0].names + groups[1].names, n_points)


# --------------------------------------------------------------------------- assembly


def _vertex_normals(pos: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals ``(V, 3)``."""
    a, b, c = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    fn = np.cross(b - a, c - a)  # (T, 3), length = 2 * area
    n = np.zeros_like(pos)
    V = pos.shape[0]
    flat = tri.reshape(-1)
    for k in range(3):
        n[:, k] = np.bincount(flat, weights=np.repeat(fn[:, k], 3), minlength=V)
    return _unit(n)


def bone_mesh(skeleton: Skeleton) -> BoneMesh:
    """The bone mesh of ``skeleton`` in its rest pose (see the module docstring).

    Returns:
        A :class:`BoneMesh`: about 10k vertices, float32 positions/normals/colours/weights,
        uint16 joints, uint32 triangles.
    """
    groups = [_bones(skeleton), _skull_and_pelvis(skeleton), _ribs(skeleton)]
    pos, jnt, wgt, col, tris, parts = [], [], [], [], [], []
    v0 = 0
    t0 = 0
    bone_rgba = np.array([*BONE_RGB, 1.0])
    light_rgba = np.array([*LIGHT_RGB, 1.0])
    for g in groups:
        B, nv, _ = g.verts.shape
        topo = _topology(g.n_rings, SEGMENTS)
        assert topo.max() == nv - 1
        tris.append((topo[None] + (v0 + nv * np.arange(B))[:, None, None]).reshape(-1, 3))
        pos.append(g.verts.reshape(-1, 3))
        jnt.append(g.joints.reshape(-1, 2))
        wgt.append(g.weights.reshape(-1))
        col.append(np.repeat(np.where(g.light[:, None], light_rgba, bone_rgba), nv, axis=0))
        for name in g.names:
            parts.append((name, t0, len(topo)))
            t0 += len(topo)
        v0 += B * nv
    positions = np.concatenate(pos)
    indices = np.concatenate(tris)
    normals = _vertex_normals(positions, indices)
    pair = np.concatenate(jnt)
    w0 = np.round(np.concatenate(wgt) * 65536.0) / 65536.0  # exact in float32, w0 + w1 == 1
    V = positions.shape[0]
    joints = np.zeros((V, 4), np.uint16)
    weights = np.zeros((V, 4), np.float32)
    first = w0 > 0
    joints[:, 0] = np.where(first, pair[:, 0], pair[:, 1])
    weights[:, 0] = np.where(first, w0, 1.0 - w0)
    both = first & (w0 < 1)
    joints[:, 1] = np.where(both, pair[:, 1], 0)
    weights[:, 1] = np.where(both, 1.0 - w0, 0.0)
    return BoneMesh(
        positions=positions.astype(np.float32),
        normals=normals.astype(np.float32),
        colors=np.concatenate(col).astype(np.float32),
        joints=joints,
        weights=weights,
        indices=indices.astype(np.uint32),
        parts=tuple(parts),
    )


__all__ = ["BoneMesh", "bone_mesh", "SEGMENTS", "N_RIBS", "BONE_RGB", "LIGHT_RGB"]
