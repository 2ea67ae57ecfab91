"""Compiled kernels of the walk generator (numba), step for step the numpy code of
:mod:`zoomorph.gait.generator`.

The numpy generator is the specification: readable, vectorised over animals, frames and legs.
These kernels compute the same numbers (tests hold them to 1e-9 m against it) without numpy's
per-call overhead and temporaries, so one cycle takes well under a millisecond and a batch of
animals runs on every core. Vectors are tuples of 3 floats, matrices tuples of 9 (row-major),
so the inner loops allocate nothing.

The pose kernel works on blocks of FB frames of one animal. The body and the leg chains, full of
branches, go frame by frame; the bone rotations, quaternions and local transforms then go joint
by joint across the block's frames, from (J, ., FB) scratch arrays, as straight-line arithmetic
that LLVM turns into SIMD code (the same numbers to the bit; bone rotation and quaternion
about 3x faster than frame by frame). Each leg chain then runs over the block's frames as one
SIMD loop of its common case (:func:`_hind_block`, :func:`_fore_block`), the scalar chain
taking the frames near a bound; the probe (:func:`_vprobe`) and the beta search
(:func:`_vsearch_beta`) are laid out the same way over an animal's phases and a key's
candidates, with polynomial sine, cosine and arctangent (:func:`_sincos`, :func:`_atan2`).

Array layout handed in by :meth:`WalkGenerator._pack` (B animals, J rig joints, S = 2 sides,
limb 0 = hind, 1 = fore):

* ``rest`` (B, J, 3) rest joint positions; ``frames`` (B, J, 3, 3) rest bone frames (rows
  e1, e2, e3) of the limb joints;
* ``L`` (B, 2, 5) bone lengths (hind: femur, tibia, metatarsus, toe, 0; fore: scapula,
  humerus, radius, metacarpal, finger); ``lat`` (B, 2, S, 2) lateral components of the
  (toe, metatarsus) / (finger, metacarpal); ``pole`` (B, 2, S, 3);
* ``offs`` (B, 5, S, 3): hip from sacrum, scapula_end from spine, shoulder from
  scapula_end, heel (hind), heel (fore) from the tip;
* ``sc`` (B, NSC) scalars (column indices below);
* interpolants as rows of knots ``x[row, :K]`` and cubics ``c[row, k, 0:4]``: ``bx`` (B, 4)
  with ``bc`` (B * 4, 3, 4), row 4 b + k holding pelvis z / roll / head z on interval k;
  ``nx`` (B, 4), ``nc`` (B, 4, 4) neck; ``sx`` (B * S, 3), ``scc`` (B * S, 3, 4) scapulae,
  row 2 b + side; ``fx`` (B * 8, KF), ``fc`` (B * 8, KF, 4) foot angles, row
  8 b + 4 limb + 2 which (0 alpha, 1 beta) + side; ``fk`` (2, 2) key counts (limb, which).
"""

from __future__ import annotations

import math
import types

import numpy as np
from numba import njit, prange
from numba.extending import intrinsic

from zoomorph.skeleton.topology import JOINT, JOINT_PARENTS, JOINTS

# Constants copied from the generator (kept equal by tests/test_kernels.py).
REACH = 0.998
BEND_MARGIN = math.radians(0.5)
WRIST_LOCK = math.radians(10.0)
CARPUS_LOCK_ROUNDS = 2
CARPUS_LOCK_RAMP = 0.1
CARPUS_LOCK_SPAN = math.radians(20.0)
LOCK_ITERATIONS = 4
LOCK_TURN_RATIO = 3.0
SHOULDER_GUARD = math.radians(3.0)
GUARD_ITERATIONS = 6
TAN_GUARD = math.tan(SHOULDER_GUARD)
FLAT_AT = 0.12
HEEL_OFF_AT = 0.6
PRE_LAND = 0.08
EDGE_PHASES = 4
EPS = 1e-12

# Columns of ``sc``.
SWING_REST, RB0, RB1, RB2, RB3, BS0, BS1, BS2, BS3 = range(9)
TRI_H0, TRI_H1, TRI_F0, TRI_F1, REST_WRIST, SHOULDER_Y, WIDTH_H, WIDTH_F = range(9, 17)
DUTY, STRIDE, CADENCE, SPEED, CENTRE_H, CENTRE_F, HEIGHT_H, HEIGHT_F = range(17, 25)
HEAD_PITCH, SCAP_SWING, HEEL_PITCH, PH_HL, PH_HR, PH_FL, PH_FR, LIM_H, LIM_F = range(25, 34)
SOFT_H, SOFT_F, HP_COS, HP_SIN, SR_COS, SR_SIN = range(34, 40)
NSC = 40

J = len(JOINTS)
PARENTS = np.array(JOINT_PARENTS, np.int64)
# Joint indices (module globals are compile-time constants for numba).
J_ROOT, J_SACRUM, J_PELVIS, J_SPINE, J_NECK, J_HEAD = (JOINT[n] for n in ("root", "sacrum", "pelvis", "spine", "neck", "head"))
J_BRAIN, J_SNOUT, J_TAIL, J_TAIL_END = (JOINT[n] for n in ("brain", "snout", "tail", "tail_end"))
J_STS, J_STE = JOINT["sternum_start"], JOINT["sternum_end"]
HIND_IDX = np.array([[JOINT[f"{n}_{s}"] for n in ("hip", "knee", "ankle", "mtp", "toe_tip")] for s in "lr"], np.int64)
FORE_IDX = np.array([[JOINT[f"{n}_{s}"] for n in ("scapula_end", "shoulder", "elbow", "wrist", "mcp", "fingertip")]
                     for s in "lr"], np.int64)

# Joints whose world rotation is, by construction, that of an earlier joint (the trunk's for the
# spine, tail and sternum, the head's for brain and snout, the last bone's for the tips): their
# world quaternion is copied and, where that joint is the parent, the local one is the identity.
_SHARE = {"spine": "sacrum", "tail": "sacrum", "tail_end": "sacrum", "sternum_start": "sacrum",
          "sternum_end": "sacrum", "brain": "head", "snout": "head", "fingertip_l": "mcp_l",
          "fingertip_r": "mcp_r", "toe_tip_l": "mtp_l", "toe_tip_r": "mtp_r"}
SAME_WORLD = np.array([JOINT[_SHARE[n]] if n in _SHARE else -1 for n in JOINTS], np.int64)
LOCAL_IDENTITY = np.array([n == "root" or (n in _SHARE and (JOINT_PARENTS[JOINT[n]] == JOINT[_SHARE[n]]
                                                            or SAME_WORLD[JOINT_PARENTS[JOINT[n]]] == JOINT[_SHARE[n]]))
                           for n in JOINTS])

assert all(p < j for j, p in enumerate(JOINT_PARENTS)), "joints must come after their parents"
assert all(SAME_WORLD[s] < 0 for s in SAME_WORLD if s >= 0), "a shared rotation's source is not shared itself"
#: Slot of each joint in WalkResult.t_moving (generator.MOVING_JOINTS), -1 for the joints whose
#: local translation is their rest offset (not written).
MOVING = (JOINT["root"], JOINT["sacrum"], JOINT["scapula_end_l"], JOINT["scapula_end_r"])
MOVE_SLOT = np.array([MOVING.index(j) if j in MOVING else -1 for j in range(len(JOINTS))], np.int64)
#: Joint whose world rotation (and quaternion) each joint has: its own, or SAME_WORLD's.
QSRC = np.array([s if s >= 0 else j for j, s in enumerate(SAME_WORLD)], np.int64)
#: Each joint's mirror image (left <-> right; a midline joint its own) and each MOVING slot's.
MIRROR_J = np.array([JOINT[n[:-2] + ("_r" if n.endswith("_l") else "_l")] if n[-2:] in ("_l", "_r") else JOINT[n]
                     for n in JOINTS], np.int64)
MIRROR_SLOT = np.array([MOVING.index(MIRROR_J[j]) for j in MOVING], np.int64)
MOVING_ROOT = np.array([JOINT_PARENTS[j] < 0 for j in MOVING])  # a root's translation is its position
#: A mirrored frame stands in for the one half a cycle later when the two frames' phases are
#: half a cycle apart to this (in cycles): the poses then differ by at most about this times
#: the fastest joint's travel per cycle (frame_times' grids: ~1e-16).
HALF_CYCLE_TOL = 1e-13
#: Frames per block of the pose kernel (its scratch: J x 16 x FB floats, 280 kB at 64).
FB = 64

_jit = njit(cache=True, fastmath=False, error_model="numpy")
#: The helpers that do the work of a frame (body, feet, chains) are inlined into their callers
#: in numba's own IR (``inline="always"``), not left to LLVM: called as functions, their tuple
#: arguments and results (up to ~40 floats) pass through memory, and LLVM keeps them as calls.
#: Inlined, the pose kernel takes about 0.7x and the probe about half the time, the same
#: numbers to the bit. The probe's and the beta search's per-foot functions (_probe_foot,
#: _feasible, ...) stay calls: inlined at each of their call sites they doubled the compile
#: time (about 6 instead of 3 minutes) for no gain.
_jin = njit(cache=True, fastmath=False, error_model="numpy", inline="always")


@intrinsic
def _borrowed(typingctx, ary):
    """The array ``ary`` without its reference count (the same view with no meminfo).

    numba increments and decrements (atomically) the count of every array argument of every
    helper call it cannot prune: in the probe that took a third of the time, and the threads
    of the parallel kernels contend for the counts of the same arrays. Helpers handed a
    borrowed array skip it. Valid only while ``ary`` lives: each kernel borrows its own
    arguments once per animal and hands the borrowed arrays down."""
    def codegen(context, builder, sig, args):
        src = context.make_array(sig.args[0])(context, builder, value=args[0])
        dst = context.make_array(sig.return_type)(context, builder)
        context.populate_array(dst, data=src.data, shape=src.shape, strides=src.strides, itemsize=src.itemsize,
                               meminfo=None)
        return dst._getvalue()
    return ary(ary), codegen


# =========================================================================== small vector maths
@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@_jit
def _mul(a, k):
    return (a[0] * k, a[1] * k, a[2] * k)


@_jit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_jit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_jit
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@_jit
def _unit(a):
    r = 1.0 / max(_norm(a), EPS)
    return (a[0] * r, a[1] * r, a[2] * r)


@_jit
def _mv(R, v):
    return (R[0] * v[0] + R[1] * v[1] + R[2] * v[2],
            R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
            R[6] * v[0] + R[7] * v[1] + R[8] * v[2])


@_jit
def _mtv(R, v):
    """R^T v."""
    return (R[0] * v[0] + R[3] * v[1] + R[6] * v[2],
            R[1] * v[0] + R[4] * v[1] + R[7] * v[2],
            R[2] * v[0] + R[5] * v[1] + R[8] * v[2])


@_jit
def _mm(A, B):
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7], A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7], A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7], A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@_jit
def _rx_cs(cs):
    """_rx from the angle's (cosine, sine)."""
    c, s = cs
    return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)


@_jit
def _pitch_cs(dy, dz, dz_target):
    """generator._pitch_cs: (cos, sin) of the trunk / neck pitch, no trigonometric calls."""
    R = math.sqrt(dy * dy + dz * dz)
    Rs = max(R, EPS)
    s = min(max(dz_target / Rs, -1.0), 1.0)
    c = math.sqrt(max(0.0, 1.0 - s * s))
    if R > EPS:
        cp, sp = dy / Rs, dz / Rs
    else:
        cp, sp = 1.0, 0.0
    return (c * cp + s * sp, s * cp - c * sp)


@_jit
def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)


@_jit
def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return (c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)


# Element access by full index, never through a sub-array: a view (``rest[b]``) costs an
# atomic increment and decrement of the array's reference count, as an array argument does
# (see _borrowed).
@_jit
def _v2(a, i, j):
    """a[i, j] of a (.., .., 3) array as a 3-vector."""
    return (a[i, j, 0], a[i, j, 1], a[i, j, 2])


@_jit
def _v3(a, i, j, k):
    """a[i, j, k] of a (.., .., .., 3) array as a 3-vector."""
    return (a[i, j, k, 0], a[i, j, k, 1], a[i, j, k, 2])


@_jit
def _lens(L, b, limb):
    """Bone lengths L[b, limb] as a 5-tuple."""
    return (L[b, limb, 0], L[b, limb, 1], L[b, limb, 2], L[b, limb, 3], L[b, limb, 4])


@_jit
def _below(d):
    return math.atan2(-d[2], d[1])


@_jit
def _turn(a, b):
    """sagittal_turn: signed turn from a to b in the (y, z) plane."""
    return math.atan2(a[1] * b[2] - a[2] * b[1], a[1] * b[1] + a[2] * b[2])


@_jit
def _cross_yz(a, b):
    """generator._cross_yz: the sign of _turn."""
    return a[1] * b[2] - a[2] * b[1]


@_jit
def _unwrap(turn, rest):
    return rest + np.mod(turn - rest + np.pi, 2 * np.pi) - np.pi


@_jit
def _dir(angle, lat):
    s = math.sqrt(max(0.0, 1.0 - lat * lat))
    return (lat, s * math.cos(angle), -s * math.sin(angle))


@_jit
def _smooth(s):
    s = min(max(s, 0.0), 1.0)
    return s * s * (3 - 2 * s)


@_jin
def _knot(x, r, K, u):
    """Interval k and local s of phase u for the periodic knots x[r, :K] (as PeriodicPchip)."""
    u = np.mod(u, 1.0)
    k = -1
    for i in range(K):
        if u >= x[r, i]:
            k += 1
    if k < 0:
        k = K - 1
    x0 = x[r, k]
    h = (x[r, k + 1] if k < K - 1 else x[r, 0] + 1.0) - x0
    uu = u + 1.0 if u < x0 else u
    return k, (uu - x0) / h


@_jit
def _cubic(c, r, k, s):
    """The cubic c[r, k] (coefficients c0..c3) at s."""
    return c[r, k, 0] + s * (c[r, k, 1] + s * (c[r, k, 2] + s * c[r, k, 3]))


@_jit
def _hermite(s, y0, y1, m0, m1):
    s2 = s * s
    s3 = s2 * s
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1


@_jit
def _fc_slope(h0, h1, d0, d1):
    if d0 * d1 > 0:
        w1, w2 = 2 * h1 + h0, h1 + 2 * h0
        return (w1 + w2) / (w1 / d0 + w2 / d1)
    return 0.0


@_jin
def _path3(s, y0, y1, y2, k1, m0, m2):
    """_hermite_path through keys at s = 0, k1, 1."""
    h0, h1 = k1, 1.0 - k1
    m1 = _fc_slope(h0, h1, (y1 - y0) / h0, (y2 - y1) / h1)
    if s >= k1:
        loc = min(max((s - k1) / h1, 0.0), 1.0)
        return _hermite(loc, y1, y2, m1 * h1, m2 * h1)
    if s >= 0.0:
        loc = min(max(s / h0, 0.0), 1.0)
        return _hermite(loc, y0, y1, m0 * h0, m1 * h0)
    return 0.0


@_jin
def _path4(s, y0, y1, y2, y3, k1, k2, m0, m3):
    """_hermite_path through keys at s = 0, k1, k2, 1."""
    h0, h1, h2 = k1, k2 - k1, 1.0 - k2
    d0, d1, d2 = (y1 - y0) / h0, (y2 - y1) / h1, (y3 - y2) / h2
    m1 = _fc_slope(h0, h1, d0, d1)
    m2 = _fc_slope(h1, h2, d1, d2)
    if s >= k2:
        loc = min(max((s - k2) / h2, 0.0), 1.0)
        return _hermite(loc, y2, y3, m2 * h2, m3 * h2)
    if s >= k1 and s < k2:
        loc = min(max((s - k1) / h1, 0.0), 1.0)
        return _hermite(loc, y1, y2, m1 * h1, m2 * h1)
    if s >= 0.0 and s < k1:
        loc = min(max(s / h0, 0.0), 1.0)
        return _hermite(loc, y0, y1, m0 * h0, m1 * h0)
    return 0.0


# =========================================================================== body
@_jin
def _body(b, u, rest, sc, bx, bc, nx, nc, sx, scc):
    """Body state at phase u: sacrum, spine, neck (points), R_trunk, R_pelvis, R_neck, R_head,
    scapula offsets (l, r)."""
    k, s = _knot(bx, b, 4, u)
    pz = _cubic(bc, 4 * b + k, 0, s)
    roll = _cubic(bc, 4 * b + k, 1, s)
    hz = _cubic(bc, 4 * b + k, 2, s)
    k, s = _knot(nx, b, 4, u)
    nz = _cubic(nc, b, k, s)
    sac0, spine0, neck0, head0 = _v2(rest, b, J_SACRUM), _v2(rest, b, J_SPINE), _v2(rest, b, J_NECK), _v2(rest, b, J_HEAD)
    off_neck = _sub(neck0, sac0)
    R_tr = _rx_cs(_pitch_cs(off_neck[1], off_neck[2], (neck0[2] - sac0[2]) + nz - pz))
    R_pe = _mm(R_tr, _ry(roll))
    sac = (sac0[0], sac0[1], sac0[2] + pz)
    spine = _add(sac, _mv(R_tr, _sub(spine0, sac0)))
    neck = _add(spine, _mv(R_tr, _sub(neck0, spine0)))
    cerv = _sub(head0, neck0)
    R_neck = _rx_cs(_pitch_cs(cerv[1], cerv[2], head0[2] + hz - neck[2]))
    R_head = _mm(R_neck, _rx_cs((sc[b, HP_COS], sc[b, HP_SIN])))
    k, s = _knot(sx, 2 * b, 3, u)
    so_l = _cubic(scc, 2 * b, k, s)
    k, s = _knot(sx, 2 * b + 1, 3, u)
    so_r = _cubic(scc, 2 * b + 1, k, s)
    return sac, spine, neck, R_tr, R_pe, R_neck, R_head, so_l, so_r


# =========================================================================== foot targets
@_jin
def _target(b, limb, side, w, sc, offs):
    """Tip target (world, before travel), foot pitch and planted pivot at local phase w."""
    d = sc[b, DUTY]
    stride = sc[b, STRIDE]
    s = sc[b, CENTRE_H + limb]
    h = sc[b, HEIGHT_H + limb]
    centre = 0.0 if limb == 0 else sc[b, SHOULDER_Y]
    D = d * stride
    yc = centre + D * (0.5 + s)
    yr = centre + D * (-0.5 + s)
    yl = yr + 0.2 * stride
    if w < d:
        y = yc - (w / d) * D
        z = 0.0
    else:
        sw = min(max((w - d) / (1 - d), 0.0), 1.0)
        v_sw = -D / d * (1 - d)
        if limb == 0:
            y = _path3(sw, yr, yl, yc, 1.0 / 3.0, v_sw, v_sw)
            z = max(_path3(sw, 0.0 * h, h, 0.0 * h, 1.0 / 3.0, 0.0 * v_sw, 0.0 * v_sw), 0.0)
        else:
            y = _path4(sw, yr, yl, yl + 0.85 * (yc - yl), yc, 1.0 / 3.0, 0.6, v_sw, v_sw)
            z = max(_path4(sw, 0.0 * h, h, 0.55 * h, 0.0 * h, 1.0 / 3.0, 0.6, 0.0 * v_sw, 0.0 * v_sw), 0.0)
    x = (-1.0 if side == 0 else 1.0) * sc[b, WIDTH_H + limb]
    # Plantigrade heel strike (generator._heel_pitch).
    hp = sc[b, HEEL_PITCH]
    if w < FLAT_AT * d:
        f = 1.0 - _smooth(w / (FLAT_AT * d))
    elif w > 1.0 - PRE_LAND:
        f = _smooth((w - (1.0 - PRE_LAND)) / PRE_LAND)
    else:
        f = 0.0
    pitch = hp * f
    tgt = (x, y, z)
    if hp > 0:
        heel = _add(tgt, _v3(offs, b, 3 + limb, side))
        tgt = _add(heel, _mv(_rx(pitch), _sub(tgt, heel)))
    pivot = 1 if (pitch > 0 and w < FLAT_AT * d) else 0
    return tgt, pitch, pivot


@_jin
def _foot(b, limb, side, u, sc, offs, fx, fc, fk):
    """One foot at body phase u: local phase w, tip target, planted pivot, and the alpha / beta
    of its keys minus the plantigrade heel pitch (generator._limb_targets + _limb_chain)."""
    w = np.mod(u - sc[b, PH_HL + 2 * limb + side], 1.0)
    tgt, pitch, pv = _target(b, limb, side, w, sc, offs)
    alpha = _foot_angle(b, limb, 0, side, w, fx, fc, fk) - pitch
    beta = _foot_angle(b, limb, 1, side, w, fx, fc, fk) - pitch
    return w, tgt, pv, alpha, beta


@_jin
def _foot_angle(b, limb, which, side, w, fx, fc, fk):
    r = 8 * b + 4 * limb + 2 * which + side
    k, s = _knot(fx, r, fk[limb, which], w)
    return _cubic(fc, r, k, s)


# =========================================================================== IK
@_jit
def _toward(root, target):
    """Distance root -> target and the unit direction (straight down when they coincide)."""
    v = _sub(target, root)
    d = _norm(v)
    if d > EPS:
        n = max(d, EPS)
        return d, (v[0] / n, v[1] / n, v[2] / n)
    return d, (0.0, 0.0, -1.0)


@_jit
def _two_bone_end(root, target, l1, l2):
    """_two_bone's end point alone (the target clamped to the chain's reach), same arithmetic."""
    d, u = _toward(root, target)
    dc = min(max(d, abs(l1 - l2)), l1 + l2)
    return (root[0] + dc * u[0], root[1] + dc * u[1], root[2] + dc * u[2])


@_jin
def _two_bone(root, target, l1, l2, pole):
    """generator.two_bone_ik for one chain: joint, end, reachable."""
    d, u = _toward(root, target)
    dmax = l1 + l2
    dmin = abs(l1 - l2)
    reachable = (d <= dmax * (1 + 1e-12)) and (d >= dmin * (1 - 1e-12))
    dc = min(max(d, dmin), dmax)
    pu = _dot(pole, u)
    w = (pole[0] - pu * u[0], pole[1] - pu * u[1], pole[2] - pu * u[2])
    wn = _norm(w)
    if wn > 1e-9:
        w = _mul(w, 1.0 / max(wn, EPS))
    else:
        au = (abs(u[0]), abs(u[1]), abs(u[2]))
        if au[0] <= au[1] and au[0] <= au[2]:
            ax = (1.0, 0.0, 0.0)
        elif au[1] <= au[2]:
            ax = (0.0, 1.0, 0.0)
        else:
            ax = (0.0, 0.0, 1.0)
        w = _unit(_cross(ax, u))
    cos_a = min(max((l1 * l1 + dc * dc - l2 * l2) / max(2 * l1 * dc, EPS), -1.0), 1.0)
    sin_a = math.sqrt(max(0.0, 1.0 - cos_a * cos_a))
    joint = (root[0] + l1 * (cos_a * u[0] + sin_a * w[0]), root[1] + l1 * (cos_a * u[1] + sin_a * w[1]),
             root[2] + l1 * (cos_a * u[2] + sin_a * w[2]))
    end = (root[0] + dc * u[0], root[1] + dc * u[1], root[2] + dc * u[2])
    return joint, end, reachable


@_jit
def _carpus_strength(w, d, flat, k_in, k_out):
    """generator.carpus_lock."""
    if w < d and w >= flat:
        return _smooth(min((w - flat) / k_in, (d - w) / k_out) / (CARPUS_LOCK_RAMP * d))
    return 0.0


@_jit
def _lock_stretch(b, side, at, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk):
    """generator.lock_stretch of animal b's natural carpus turn (no lock) where its forelimb
    ``side``'s lock starts or ends, at local phase ``at`` (WalkGenerator._lock_stretch)."""
    u = np.mod(sc[b, PH_FL + side] + at, 1.0)
    _, spine, _, R_tr, _, _, _, so_l, so_r = _body(b, u, rest, sc, bx, bc, nx, nc, sx, scc)
    w, tgt, _, alpha, beta = _foot(b, 1, side, u, sc, offs, fx, fc, fk)
    _, _, el, wr, mc, _, _, _, _, _ = _fore_at(b, side, spine, R_tr, so_l if side == 0 else so_r, tgt, alpha, beta, sc,
                                               L, lat, pole, offs, True, sc[b, SOFT_F], w, sc[b, DUTY], 0.0, True)
    return max(1.0, -_turn(_sub(wr, el), _sub(mc, wr)) / CARPUS_LOCK_SPAN)


@_jit
def _window(w, d):
    """generator.stance_window."""
    if w < d:
        return math.sin(math.pi * min(w / d, 1.0)) ** 2
    return 0.0


@_jit
def _soft_reach(d, reach, width):
    """generator.soft_reach for one distance."""
    d0 = reach - width
    if d > d0:
        return d0 + width * math.tanh(max(d - d0, 0.0) / max(width, 1e-12))
    return d


@_jin
def _reach_target(d, reach, width, joint, end, top):
    """generator.reach_target for one chain."""
    my, mz = end[1] - joint[1], end[2] - joint[2]
    gy, gz = end[1] - top[1], end[2] - top[2]
    sin = abs(my * gz - mz * gy) / max(math.sqrt(my * my + mz * mz) * math.sqrt(gy * gy + gz * gz), 1e-12)
    x = min(max(sin / 0.5, 0.0), 1.0)
    c = x * x * (3.0 - 2.0 * x)
    return min(d - (d - _soft_reach(d, reach, width)) * c, reach)


@_jin
def _reach_goal(d, reach, soft, w, wd, joint, end, top):
    """_reach_target with the soft zone's width ``soft * _window(w, wd)`` worked out only where it
    can matter: a distance of at most ``reach - soft`` is its own target whatever the window
    (the same number: _soft_reach returns it unchanged, and so does the blend)."""
    if d <= reach - soft:
        return d
    return _reach_target(d, reach, soft * _window(w, wd), joint, end, top)


@_jin
def _circle_circle(c1y, c1z, r1, c2y, c2z, r2, py, pz):
    dy, dz = c2y - c1y, c2z - c1z
    d = math.sqrt(dy * dy + dz * dz)
    ok = (d <= r1 + r2) and (d >= abs(r1 - r2)) and (d > EPS)
    ds = max(d, EPS)
    a = (r1 * r1 - r2 * r2 + ds * ds) / (2 * ds)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    ey, ez = dy / ds, dz / ds
    ny, nz = -ez, ey
    by, bz = c1y + a * ey, c1z + a * ez
    p1y, p1z = by + h * ny, bz + h * nz
    p2y, p2z = by - h * ny, bz - h * nz
    if ok:
        # squared distances: the same choice as comparing the distances (barring a tie to the ulp)
        if (p1y - py) ** 2 + (p1z - pz) ** 2 <= (p2y - py) ** 2 + (p2z - pz) ** 2:
            return p1y, p1z, True
        return p2y, p2z, True
    f = 1.0 if d > r1 + r2 else -1.0
    return c1y + r1 * ey * f, c1z + r1 * ez * f, False


@_jin
def _reach_repair(joint, length, lat, top, end, reach):
    """Turn the bone joint -> end (metatarsus about the MTP, metacarpal about the MCP) until
    ``end`` is at distance ``reach`` from ``top`` (hip, shoulder): circle (joint, length) meets
    circle (top, reach) in end's sagittal plane. Returns the new angle below horizontal, the new end
    and whether the circles met."""
    s = math.sqrt(max(0.0, 1.0 - lat * lat))
    dx = end[0] - top[0]
    r2 = math.sqrt(max(reach * reach - dx * dx, 1e-12))
    hy, hz, ok = _circle_circle(joint[1], joint[2], length * s, top[1], top[2], r2, end[1], end[2])
    beta = math.atan2(-(joint[2] - hz), joint[1] - hy)
    return beta, _sub(joint, _mul(_dir(beta, lat), length)), ok


@_jin
def _hind_chain(hip, toe, alpha, beta, L, lat_toe, lat_meta, pole, repair, ankle_rest, soft, w, wd):
    """generator._hind_chain: knee, ankle, mtp, toe, beta, reachable, ankle_goal. The soft reach
    zone's width is soft * _window(w, wd) (:func:`_reach_goal`)."""
    mtp = _sub(toe, _mul(_dir(alpha, lat_toe), L[3]))
    ankle = _sub(mtp, _mul(_dir(beta, lat_meta), L[2]))
    reach = REACH * (L[0] + L[1])
    ok = True
    if repair:
        d = _norm(_sub(ankle, hip))
        target = _reach_goal(d, reach, soft, w, wd, mtp, ankle, hip)
        if target < d:
            beta, ankle, hit = _reach_repair(mtp, L[2], lat_meta, hip, ankle, target)
            ok = hit or not (d > reach)  # an easing the turn cannot reach fully ends at the nearest
    knee, end, reach_ok = _two_bone(hip, ankle, L[0], L[1], pole)
    goal = ankle
    if repair:
        sign = 1.0 if ankle_rest >= 0 else -1.0
        for _ in range(3):
            tau = _below(_sub(end, knee))
            if not (sign * _unwrap(tau - beta, ankle_rest) < BEND_MARGIN):
                break
            beta = tau - sign * BEND_MARGIN * 1.01
            ankle = _sub(mtp, _mul(_dir(beta, lat_meta), L[2]))
            knee, end, reach_ok = _two_bone(hip, ankle, L[0], L[1], pole)
            ok = ok and (_norm(_sub(ankle, hip)) <= (L[0] + L[1]))
            goal = ankle
    if not reach_ok:
        mtp = _add(end, _mul(_dir(beta, lat_meta), L[2]))
        toe = _add(mtp, _mul(_dir(alpha, lat_toe), L[3]))
    return knee, end, mtp, toe, beta, ok and reach_ok, goal


@_jit
def _arm_pole(R_th, v, pole, rest_cs):
    """The elbow's pole in the world (generator._fore_chain): the rest pole (thorax frame) turned
    about the thorax's x axis by the arm's swing from rest, -(below(v) - swing_rest), v the
    wrist from the scapula's top in the thorax frame, rest_cs the cosine and sine of swing_rest
    (the angle difference formulas: no transcendental call)."""
    n = max(math.sqrt(v[1] * v[1] + v[2] * v[2]), EPS)
    cs, sn = v[1] / n, -v[2] / n  # cos, sin of below(v)
    cd, sd = cs * rest_cs[0] + sn * rest_cs[1], sn * rest_cs[0] - cs * rest_cs[1]  # of the swing
    return _mv(R_th, (pole[0], cd * pole[1] + sd * pole[2], cd * pole[2] - sd * pole[1]))


@_jit
def _lock_pose(b, scap, R_th, mcp, L, lat_mc, pole, scap_vec, swing_rest, rest_cs, k_swing):
    """generator._lock_pose: wrist, R_scap, shoulder, elbow, end, reachable, carpus turn."""
    w = _sub(mcp, _mul(_dir(b, lat_mc), L[3]))
    v = _mtv(R_th, _sub(w, scap))
    R = _mm(R_th, _rx(-k_swing * (_below(v) - swing_rest)))
    sh = _add(scap, _mv(R, scap_vec))
    el, end, ok = _two_bone(sh, w, L[1], L[2], _arm_pole(R_th, v, pole, rest_cs))
    return w, R, sh, el, end, ok, _turn(_sub(end, el), _sub(mcp, end))


@_jin
def _carpus_lock(scap, R_th, tip, mcp, beta, wrist, elbow, end, shoulder, R_scap, L, lat_mc, pole, scap_vec,
                 swing_rest, rest_cs, k_swing, lock):
    """generator._carpus_lock for one chain whose IK gave elbow, end: the metacarpal turned from
    beta toward the digit's line until the carpus keeps (1 - lock) of its turn (regula falsi on
    the chain), no further than the digit's line, LOCK_TURN_RATIO times the turn asked for
    and the reach. Returns beta, wrist, shoulder, R_scap, elbow, end, reachable."""
    if not (_cross_yz(_sub(end, elbow), _sub(mcp, end)) < 0.0 and _cross_yz(_sub(mcp, end), _sub(tip, mcp)) > 0.0):
        return beta, wrist, shoulder, R_scap, elbow, end, True
    c0 = _turn(_sub(end, elbow), _sub(mcp, end))
    cs = c0 * (1.0 - lock)
    most = min(_turn(_sub(mcp, end), _sub(tip, mcp)), LOCK_TURN_RATIO * (cs - c0))
    cap = max(REACH * (L[1] + L[2]), _norm(_sub(wrist, shoulder)))
    w, R, sh, el, en, ok, c = _lock_pose(beta - most, scap, R_th, mcp, L, lat_mc, pole, scap_vec, swing_rest, rest_cs,
                                         k_swing)
    lo, f_lo = 0.0, c0 - cs
    hi, f_hi = most, c - cs
    if f_hi > 0.0:
        for _ in range(LOCK_ITERATIONS):  # the last pose is the answer's (hi), kept
            x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            w, R, sh, el, en, ok, c = _lock_pose(beta - x, scap, R_th, mcp, L, lat_mc, pole, scap_vec, swing_rest,
                                                 rest_cs, k_swing)
            fx = c - cs
            if fx * f_hi < 0.0:
                lo, f_lo = hi, f_hi
            else:
                f_lo = 0.5 * f_lo
            hi, f_hi = x, fx
        most = hi
    if _norm(_sub(w, sh)) > cap:
        # out of reach: back to where circle (MCP, metacarpal) meets circle (shoulder, cap)
        s = math.sqrt(max(0.0, 1.0 - lat_mc * lat_mc))
        far = w
        for _ in range(CARPUS_LOCK_ROUNDS):
            r2 = math.sqrt(max(cap * cap - (far[0] - sh[0]) ** 2, 1e-12))
            hy, hz, hit = _circle_circle(mcp[1], mcp[2], L[3] * s, sh[1], sh[2], r2, far[1], far[2])
            if hit:
                bb = math.atan2(-(mcp[2] - hz), mcp[1] - hy)
                most = min(max(math.atan2(math.sin(beta - bb), math.cos(beta - bb)), 0.0), most)
            sh = _lock_pose(beta - most, scap, R_th, mcp, L, lat_mc, pole, scap_vec, swing_rest, rest_cs, k_swing)[2]
        w, R, sh, el, en, ok, c = _lock_pose(beta - most, scap, R_th, mcp, L, lat_mc, pole, scap_vec, swing_rest,
                                             rest_cs, k_swing)
    return beta - most, w, sh, R, el, en, ok


@_jit
def _guard_pose(psi, scap, R_scap, wrist, L, pole_w, scap_vec):
    """_shoulder_guard's chain with the scapula turned psi further: shoulder turn + guard, R, ..."""
    R = _mm(R_scap, _rx(psi))
    sh = _add(scap, _mv(R, scap_vec))
    el, en, ok = _two_bone(sh, wrist, L[1], L[2], pole_w)
    return _turn(_sub(sh, scap), _sub(el, sh)) + SHOULDER_GUARD, R, sh, el, en, ok


@_jit
def _near_straight(a, b):
    """generator._shoulder_guard's test: b within SHOULDER_GUARD of a's line, or past it."""
    dt = a[1] * b[1] + a[2] * b[2]
    return dt > 0.0 and _cross_yz(a, b) > -TAN_GUARD * dt


@_jit
def _shoulder_guard(scap, R_th, wrist, R_scap, shoulder, elbow, end, ok, L, pole, rest_cs, scap_vec):
    """generator._shoulder_guard for one chain whose line shoulder -> wrist comes near the
    scapula's: R_scap, shoulder, elbow, end, reachable (a call, not inlined: it is rare)."""
    pole_w = _arm_pole(R_th, _mtv(R_th, _sub(wrist, scap)), pole, rest_cs)
    a = _sub(shoulder, scap)
    f_lo, R, sh, el, en, k_ok = _guard_pose(0.0, scap, R_scap, wrist, L, pole_w, scap_vec)
    if not (k_ok and _near_straight(a, _sub(el, shoulder))):
        return R_scap, shoulder, elbow, end, ok
    aw, as_ = _mtv(R_th, _sub(wrist, scap)), _mtv(R_th, a)
    n_aw, ls = math.hypot(aw[1], aw[2]), math.hypot(as_[1], as_[2])
    sm = math.sin(SHOULDER_GUARD)
    sw_len = -ls * math.cos(SHOULDER_GUARD) + math.sqrt(max(n_aw * n_aw - (ls * sm) ** 2, 0.0))
    alpha = math.asin(min(max(sw_len * sm / max(n_aw, 1e-12), -1.0), 1.0))
    x = math.atan2(aw[2], aw[1]) + alpha - math.atan2(as_[2], as_[1])
    lo = 0.0
    hi = math.atan2(math.sin(x), math.cos(x))
    f_hi, R, sh, el, en, k_ok = _guard_pose(hi, scap, R_scap, wrist, L, pole_w, scap_vec)
    if not f_hi <= 0.0:
        return R_scap, shoulder, elbow, end, ok
    for _ in range(GUARD_ITERATIONS):  # the last pose is the answer's (hi), kept
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        fx, R, sh, el, en, k_ok = _guard_pose(x, scap, R_scap, wrist, L, pole_w, scap_vec)
        if fx * f_hi < 0.0:
            lo, f_lo = hi, f_hi
        else:
            f_lo = 0.5 * f_lo
        hi, f_hi = x, fx
    if not k_ok:  # a guard the arm cannot reach is dropped: it never makes a chain unreachable
        return R_scap, shoulder, elbow, end, ok
    return R, sh, el, en, k_ok


@_jin
def _fore_chain(scap, R_th, tip, alpha, beta, L, lat_finger, lat_mc, pole, scap_vec, swing_rest, rest_cs, k_swing,
                repair, soft, w, wd, lock, guard):
    """generator._fore_chain: shoulder, elbow, wrist, mcp, tip, beta, R_scap, reachable, wrist_goal.
    guard: the shoulder guard (not in the probe: it never makes a chain unreachable, and its
    call slowed the probe's chains by two thirds where it was only looked at)."""
    mcp = _sub(tip, _mul(_dir(alpha, lat_finger), L[4]))
    wrist = _sub(mcp, _mul(_dir(beta, lat_mc), L[3]))
    reach = REACH * (L[1] + L[2])
    ok = True
    R_scap = R_th
    shoulder = scap
    target, d, v = reach, 0.0, (0.0, 0.0, 0.0)
    for it in range(3 if repair else 1):
        v = _mtv(R_th, _sub(wrist, scap))
        phi = -k_swing * (_below(v) - swing_rest)
        R_scap = _mm(R_th, _rx(phi))
        shoulder = _add(scap, _mv(R_scap, scap_vec))
        if not repair:
            break
        if it == 0:
            d = _norm(_sub(wrist, shoulder))
            target = _reach_goal(d, reach, soft, w, wd, mcp, wrist, shoulder)
            if not (target < d):
                break
        beta, wrist, hit = _reach_repair(mcp, L[3], lat_mc, shoulder, wrist, target)
        ok = hit or not (d > reach)  # an easing the turn cannot reach fully ends at the nearest
    goal = wrist
    elbow, end, reach_ok = _two_bone(shoulder, wrist, L[1], L[2], _arm_pole(R_th, v, pole, rest_cs))
    if lock > 0.0 and reach_ok:
        beta, wrist, shoulder, R_scap, elbow, end, reach_ok = _carpus_lock(
            scap, R_th, tip, mcp, beta, wrist, elbow, end, shoulder, R_scap, L, lat_mc, pole, scap_vec,
            swing_rest, rest_cs, k_swing, lock)
    if guard and repair and reach_ok and _near_straight(_sub(shoulder, scap), _sub(wrist, shoulder)):
        R_scap, shoulder, elbow, end, reach_ok = _shoulder_guard(scap, R_th, wrist, R_scap, shoulder, elbow, end,
                                                                 reach_ok, L, pole, rest_cs, scap_vec)
    if not reach_ok:
        mcp = _add(end, _mul(_dir(beta, lat_mc), L[3]))
        tip = _add(mcp, _mul(_dir(alpha, lat_finger), L[4]))
    return shoulder, elbow, end, mcp, tip, beta, R_scap, ok and reach_ok, goal


@_jin
def _hind_at(b, side, sac, R_pe, tgt, alpha, beta, sc, L, lat, pole, offs, repair, soft, w, wd):
    hip = _add(sac, _mv(R_pe, _v3(offs, b, 0, side)))
    pl = _mv(R_pe, _v3(pole, b, 0, side))
    knee, ankle, mtp, toe, beta, ok, goal = _hind_chain(hip, tgt, alpha, beta, _lens(L, b, 0), lat[b, 0, side, 0],
                                                        lat[b, 0, side, 1], pl, repair, sc[b, RB1], soft, w, wd)
    return hip, knee, ankle, mtp, toe, beta, ok, goal


@_jin
def _fore_at(b, side, spine, R_tr, so, tgt, alpha, beta, sc, L, lat, pole, offs, repair, soft, w, wd, lock, guard):
    o = _v3(offs, b, 1, side)
    scap = _add(spine, _mv(R_tr, (o[0], o[1], o[2] + so)))
    return (scap,) + _fore_chain(scap, R_tr, tgt, alpha, beta, _lens(L, b, 1), lat[b, 1, side, 0], lat[b, 1, side, 1],
                                 _v3(pole, b, 1, side), _v3(offs, b, 2, side), sc[b, SWING_REST],
                                 (sc[b, SR_COS], sc[b, SR_SIN]), sc[b, SCAP_SWING], repair, soft, w, wd, lock,
                                 guard)


# =========================================================================== rotations
@_jit
def _off(rest, b, i, j):
    """Rest offset of animal b from joint i to joint j."""
    return (rest[b, j, 0] - rest[b, i, 0], rest[b, j, 1] - rest[b, i, 1], rest[b, j, 2] - rest[b, i, 2])


@_jit
def _putR(Rw, j, i, R):
    """Frame i of joint j's world rotation in the block's (J, 9, FB) scratch."""
    for c in range(9):
        Rw[j, c, i] = R[c]


@_jit
def _putP(pos, P, b, f, i, j, v, dy):
    """Joint j's world position v: moved dy forward (travel) into the output, as it is into the
    block (bone directions come from positions before travel, as in the numpy generator)."""
    pos[b, f, j, 0], pos[b, f, j, 1], pos[b, f, j, 2] = v[0], v[1] + dy, v[2]
    P[j, 0, i], P[j, 1, i], P[j, 2, i] = v[0], v[1], v[2]


@_jit
def _align_block(frames, b, j, ja, jb, girdle, P, Rw, n):
    """generator._align for frames 0..n-1 of the block: Rw[j], the world rotation taking the rest
    bone frame ``frames[b, j]`` (rows e1, e2, e3) to the bone P[ja] -> P[jb], its lateral axis
    the first column of Rw[girdle] (the pelvis' or the trunk's), or world x when girdle < 0.
    Straight-line arithmetic across frames, so LLVM vectorises it."""
    f00, f01, f02 = frames[b, j, 0, 0], frames[b, j, 0, 1], frames[b, j, 0, 2]
    f10, f11, f12 = frames[b, j, 1, 0], frames[b, j, 1, 1], frames[b, j, 1, 2]
    f20, f21, f22 = frames[b, j, 2, 0], frames[b, j, 2, 1], frames[b, j, 2, 2]
    g = max(girdle, 0)
    for i in range(n):
        dx, dy, dz = P[jb, 0, i] - P[ja, 0, i], P[jb, 1, i] - P[ja, 1, i], P[jb, 2, i] - P[ja, 2, i]
        r = 1.0 / max(math.sqrt(dx * dx + dy * dy + dz * dz), EPS)
        e1x, e1y, e1z = dx * r, dy * r, dz * r
        if girdle >= 0:
            lx, ly, lz = Rw[g, 0, i], Rw[g, 3, i], Rw[g, 6, i]
        else:
            lx, ly, lz = 1.0, 0.0, 0.0
        le = lx * e1x + ly * e1y + lz * e1z
        gx, gy, gz = lx - le * e1x, ly - le * e1y, lz - le * e1z
        r = 1.0 / max(math.sqrt(gx * gx + gy * gy + gz * gz), EPS)
        e2x, e2y, e2z = gx * r, gy * r, gz * r
        e3x, e3y, e3z = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
        Rw[j, 0, i] = e1x * f00 + e2x * f10 + e3x * f20
        Rw[j, 1, i] = e1x * f01 + e2x * f11 + e3x * f21
        Rw[j, 2, i] = e1x * f02 + e2x * f12 + e3x * f22
        Rw[j, 3, i] = e1y * f00 + e2y * f10 + e3y * f20
        Rw[j, 4, i] = e1y * f01 + e2y * f11 + e3y * f21
        Rw[j, 5, i] = e1y * f02 + e2y * f12 + e3y * f22
        Rw[j, 6, i] = e1z * f00 + e2z * f10 + e3z * f20
        Rw[j, 7, i] = e1z * f01 + e2z * f11 + e3z * f21
        Rw[j, 8, i] = e1z * f02 + e2z * f12 + e3z * f22


@_jit
def _quat_block(Rw, j, Q, n):
    """motion.quat_from_matrix (Shepperd, x y z w, w >= 0) of Rw[j] for frames 0..n-1 of the
    block, into Q[j]: its branch on the largest diagonal term written as selects, so LLVM
    vectorises it."""
    for i in range(n):
        m00, m01, m02 = Rw[j, 0, i], Rw[j, 1, i], Rw[j, 2, i]
        m10, m11, m12 = Rw[j, 3, i], Rw[j, 4, i], Rw[j, 5, i]
        m20, m21, m22 = Rw[j, 6, i], Rw[j, 7, i], Rw[j, 8, i]
        tr = m00 + m11 + m22
        k1 = m00 > tr
        best = m00 if k1 else tr
        k2 = m11 > best
        best = m11 if k2 else best
        k3 = m22 > best
        s21, s02, s10 = m21 - m12, m02 - m20, m10 - m01
        a01, a02, a12 = m01 + m10, m02 + m20, m12 + m21
        if k3:
            tk = 1 - m00 - m11 + m22
        elif k2:
            tk = 1 - m00 + m11 - m22
        elif k1:
            tk = 1 + m00 - m11 - m22
        else:
            tk = 1 + tr
        s = math.sqrt(max(tk, 0.0)) / 2
        r = 0.25 / s
        x = a02 * r if k3 else (a01 * r if k2 else (s if k1 else s21 * r))
        y = a12 * r if k3 else (s if k2 else (a01 * r if k1 else s02 * r))
        z = s if k3 else (a12 * r if k2 else (a02 * r if k1 else s10 * r))
        w = s10 * r if k3 else (s02 * r if k2 else (s21 * r if k1 else s))
        nn = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
        if w < 0:
            nn = -nn
        Q[j, 0, i], Q[j, 1, i], Q[j, 2, i], Q[j, 3, i] = x * nn, y * nn, z * nn, w * nn


@_jit
def _rotations(b, f0, n, frames, P, Rw, Q, D, q_local, t_moving):
    """Frames f0..f0+n-1 of animal b from the block's positions P, travel D and given rotations
    Rw (root, trunk, pelvis, neck, head, scapulae): the limb bones' world rotations, every
    joint's world quaternion (scratch), and the local quaternions and the translations of the
    moving joints (parent frames; from the travelled positions, as in the numpy generator)."""
    for limb in range(2):
        idx = HIND_IDX if limb == 0 else FORE_IDX
        first = 0 if limb == 0 else 1  # the scapula's rotation is given
        girdle = J_PELVIS if limb == 0 else J_SACRUM
        for side in range(2):
            for k in range(first, idx.shape[1] - 1):
                _align_block(frames, b, idx[side, k], idx[side, k], idx[side, k + 1],
                             girdle if k < first + 2 else -1, P, Rw, n)
    for j in range(J):
        if SAME_WORLD[j] < 0:
            _quat_block(Rw, j, Q, n)
    for j in range(J):
        qj = QSRC[j]
        p_ = PARENTS[j]
        m = MOVE_SLOT[j]
        if p_ < 0:
            for i in range(n):
                f = f0 + i
                q_local[b, f, j, 0], q_local[b, f, j, 1] = Q[qj, 0, i], Q[qj, 1, i]
                q_local[b, f, j, 2], q_local[b, f, j, 3] = Q[qj, 2, i], Q[qj, 3, i]
                t_moving[b, f, m, 0], t_moving[b, f, m, 1], t_moving[b, f, m, 2] = P[j, 0, i], P[j, 1, i] + D[i], P[j, 2, i]
            continue
        qp = QSRC[p_]
        if LOCAL_IDENTITY[j]:
            for i in range(n):
                f = f0 + i
                q_local[b, f, j, 0], q_local[b, f, j, 1], q_local[b, f, j, 2], q_local[b, f, j, 3] = 0.0, 0.0, 0.0, 1.0
        else:
            for i in range(n):
                px, py, pz, pw = -Q[qp, 0, i], -Q[qp, 1, i], -Q[qp, 2, i], Q[qp, 3, i]
                qx, qy, qz, qw = Q[qj, 0, i], Q[qj, 1, i], Q[qj, 2, i], Q[qj, 3, i]
                x = pw * qx + px * qw + py * qz - pz * qy
                y = pw * qy - px * qz + py * qw + pz * qx
                z = pw * qz + px * qy - py * qx + pz * qw
                w = pw * qw - px * qx - py * qy - pz * qz
                sg = -1.0 if w < 0 else 1.0
                f = f0 + i
                q_local[b, f, j, 0], q_local[b, f, j, 1] = sg * x, sg * y
                q_local[b, f, j, 2], q_local[b, f, j, 3] = sg * z, sg * w
        if m < 0:
            continue
        rp = QSRC[p_]
        for i in range(n):
            vx, vy, vz = P[j, 0, i] - P[p_, 0, i], (P[j, 1, i] + D[i]) - (P[p_, 1, i] + D[i]), P[j, 2, i] - P[p_, 2, i]
            f = f0 + i
            t_moving[b, f, m, 0] = Rw[rp, 0, i] * vx + Rw[rp, 3, i] * vy + Rw[rp, 6, i] * vz
            t_moving[b, f, m, 1] = Rw[rp, 1, i] * vx + Rw[rp, 4, i] * vy + Rw[rp, 7, i] * vz
            t_moving[b, f, m, 2] = Rw[rp, 2, i] * vx + Rw[rp, 5, i] * vy + Rw[rp, 8, i] * vz


# =========================================================================== leg chains over a block
# Rows of the pose kernel's chain inputs IN (N_IN * FB,), row k at k * FB (a constant stride:
# with runtime row strides LLVM would not vectorise the chain loops, "too many memory checks
# needed"): sacrum, pelvis rotation (row-major),
# spine, the trunk pitch's cos and sin, the scapula offsets (l, r), then per foot (FEET order,
# NI rows each) its tip target, alpha, beta, local phase and carpus lock strength.
I_SAC, I_RPE, I_SP, I_CT, I_ST, I_SO, I_FEET = 0, 3, 12, 15, 16, 17, 19
NI = 7
N_IN = I_FEET + 4 * NI
#: Rows of the chains' results CH: the chain's points (hind: hip, knee, ankle, mtp, toe; fore:
#: scapula_end, shoulder, elbow, wrist, mcp, fingertip) and (fore) the scapula's rotation.
N_CH = 27


@_jin
def _rows9(a, r, i):
    """Rows r..r+8 of the block array a (rows at a stride of FB) at frame i, as a 9-tuple."""
    return (a[r * FB + i], a[(r + 1) * FB + i], a[(r + 2) * FB + i], a[(r + 3) * FB + i], a[(r + 4) * FB + i],
            a[(r + 5) * FB + i], a[(r + 6) * FB + i], a[(r + 7) * FB + i], a[(r + 8) * FB + i])


@_jin
def _hind_block(b, side, n, r, IN, CH, sc, L, lat, pole, offs):
    """The hind chain (:func:`_hind_chain` of the pose kernel) at the block's n frames where it
    takes its common case: within the reach less the soft zone (no easing, no repair), the hock
    clear of its bend margin, the IK within reach. Its points into CH; CH[0] NaN at the frames
    left to the scalar chain (within a guard band of any of those bounds)."""
    oh = (offs[b, 0, side, 0], offs[b, 0, side, 1], offs[b, 0, side, 2])
    p0 = (pole[b, 0, side, 0], pole[b, 0, side, 1], pole[b, 0, side, 2])
    L0, L1, L2, L3 = L[b, 0, 0], L[b, 0, 1], L[b, 0, 2], L[b, 0, 3]
    lt, lm = lat[b, 0, side, 0], lat[b, 0, side, 1]
    s_t, s_m = math.sqrt(max(0.0, 1.0 - lt * lt)), math.sqrt(max(0.0, 1.0 - lm * lm))
    reach = REACH * (L0 + L1)
    hi_d = (reach - sc[b, SOFT_H]) * (1.0 - GUARD_REL)
    lo_d = abs(L0 - L1) * (1.0 + GUARD_REL)
    ankle_rest = sc[b, RB1]
    sign = 1.0 if ankle_rest >= 0 else -1.0
    for i in range(n):
        sac = (IN[I_SAC * FB + i], IN[(I_SAC + 1) * FB + i], IN[(I_SAC + 2) * FB + i])
        R_pe = _rows9(IN, I_RPE, i)
        hip = _add(sac, _mv(R_pe, oh))
        pl = _mv(R_pe, p0)
        toe = (IN[r * FB + i], IN[(r + 1) * FB + i], IN[(r + 2) * FB + i])
        beta = IN[(r + 4) * FB + i]
        mtp = _bone_v(toe, IN[(r + 3) * FB + i], lt, s_t, L3)
        ankle = _bone_v(mtp, beta, lm, s_m, L2)
        knee, end, d, wn = _ik_v(hip, ankle, L0, L1, pl)
        bend, seam = _unwrap_v(_atan2(-(end[2] - knee[2]), end[1] - knee[1]) - beta, ankle_rest)
        slow = ((d > hi_d) or (d < lo_d) or (wn <= 1e-6) or (sign * bend < BEND_MARGIN + GUARD_ANGLE)
                or (seam < GUARD_ANGLE))
        CH[0 * FB + i] = np.nan if slow else hip[0]
        CH[1 * FB + i], CH[2 * FB + i] = hip[1], hip[2]
        CH[3 * FB + i], CH[4 * FB + i], CH[5 * FB + i] = knee
        CH[6 * FB + i], CH[7 * FB + i], CH[8 * FB + i] = end
        CH[9 * FB + i], CH[10 * FB + i], CH[11 * FB + i] = mtp
        CH[12 * FB + i], CH[13 * FB + i], CH[14 * FB + i] = toe


@_jin
def _fore_block(b, side, n, r, IN, CH, sc, L, lat, pole, offs):
    """:func:`_hind_block` for a forelimb (:func:`_fore_chain`): its common case also has no
    carpus lock at work (no lock, or a carpus that does not flex against the digit) and the
    shoulder clear of the guard's test; the scapula's rotation into CH[18:27]."""
    o = (offs[b, 1, side, 0], offs[b, 1, side, 1], offs[b, 1, side, 2])
    sv = (offs[b, 2, side, 0], offs[b, 2, side, 1], offs[b, 2, side, 2])
    pb = (pole[b, 1, side, 0], pole[b, 1, side, 1], pole[b, 1, side, 2])
    L1, L2, L3, L4 = L[b, 1, 1], L[b, 1, 2], L[b, 1, 3], L[b, 1, 4]
    lf, lm = lat[b, 1, side, 0], lat[b, 1, side, 1]
    s_f, s_m = math.sqrt(max(0.0, 1.0 - lf * lf)), math.sqrt(max(0.0, 1.0 - lm * lm))
    rest_cs = (sc[b, SR_COS], sc[b, SR_SIN])
    swing_rest, k_swing = sc[b, SWING_REST], sc[b, SCAP_SWING]
    reach = REACH * (L1 + L2)
    hi_d = (reach - sc[b, SOFT_F]) * (1.0 - GUARD_REL)
    lo_d = abs(L1 - L2) * (1.0 + GUARD_REL)
    for i in range(n):
        ct, st = IN[I_CT * FB + i], IN[I_ST * FB + i]
        R_tr = (1.0, 0.0, 0.0, 0.0, ct, -st, 0.0, st, ct)
        spine = (IN[I_SP * FB + i], IN[(I_SP + 1) * FB + i], IN[(I_SP + 2) * FB + i])
        scap = _add(spine, _mv(R_tr, (o[0], o[1], o[2] + IN[(I_SO + side) * FB + i])))
        tip = (IN[r * FB + i], IN[(r + 1) * FB + i], IN[(r + 2) * FB + i])
        mcp = _bone_v(tip, IN[(r + 3) * FB + i], lf, s_f, L4)
        wrist = _bone_v(mcp, IN[(r + 4) * FB + i], lm, s_m, L3)
        v, R_scap, sh = _swing_v(R_tr, scap, wrist, k_swing, swing_rest, sv)
        el, en, d, wn = _ik_v(sh, wrist, L1, L2, _arm_pole(R_tr, v, pb, rest_cs))
        # the carpus lock's own test (_carpus_lock returns the chain unchanged where it fails)
        x1, x2 = _cross_yz(_sub(en, el), _sub(mcp, en)), _cross_yz(_sub(mcp, en), _sub(tip, mcp))
        lock = (IN[(r + 6) * FB + i] > 0.0) and (x1 < GUARD_CROSS) and (x2 > -GUARD_CROSS)
        # the shoulder guard's test (_near_straight), with a band
        a, w_ = _sub(sh, scap), _sub(wrist, sh)
        dt = a[1] * w_[1] + a[2] * w_[2]
        guard = (dt > -GUARD_CROSS) and (_cross_yz(a, w_) > -TAN_GUARD * dt - GUARD_CROSS)
        slow = (d > hi_d) or (d < lo_d) or (wn <= 1e-6) or lock or guard
        CH[0 * FB + i] = np.nan if slow else scap[0]
        CH[1 * FB + i], CH[2 * FB + i] = scap[1], scap[2]
        CH[3 * FB + i], CH[4 * FB + i], CH[5 * FB + i] = sh
        CH[6 * FB + i], CH[7 * FB + i], CH[8 * FB + i] = el
        CH[9 * FB + i], CH[10 * FB + i], CH[11 * FB + i] = en
        CH[12 * FB + i], CH[13 * FB + i], CH[14 * FB + i] = mcp
        CH[15 * FB + i], CH[16 * FB + i], CH[17 * FB + i] = tip
        CH[18 * FB + i], CH[19 * FB + i], CH[20 * FB + i] = R_scap[0], R_scap[1], R_scap[2]
        CH[21 * FB + i], CH[22 * FB + i], CH[23 * FB + i] = R_scap[3], R_scap[4], R_scap[5]
        CH[24 * FB + i], CH[25 * FB + i], CH[26 * FB + i] = R_scap[6], R_scap[7], R_scap[8]


# =========================================================================== kernels
def _evaluate(t, travel, mirror, rest, frames, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk,
             pos, q_local, t_moving, contacts, targets, reachable, pivot):
    """Poses at times t (B, F): fills the output arrays (WalkResult's fields) in place.

    mirror: where an animal's walk is mirror-symmetric (:func:`_mirrored`) and its second half
    of frames lies half a cycle after its first half (:func:`_half_apart`, every cycle that
    frame_times samples with an even frame count), only the first half is computed; the second
    is its mirror image (:func:`_mirror_half`), to rounding (~1e-15 m; the tests hold it to
    the full evaluation and to the numpy generator)."""
    for b in prange(t.shape[0]):
        _evaluate_animal(b, t, travel, mirror, rest, frames, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk,
                         pos, q_local, t_moving, contacts, targets, reachable, pivot, np.empty((J, 3, FB)),
                         np.empty((J, 9, FB)), np.empty((J, 4, FB)), np.empty(FB), np.empty(N_IN * FB),
                         np.empty(N_CH * FB))


@_jit
def _evaluate_animal(b, t, travel, mirror, rest, frames, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk,
                     pos, q_local, t_moving, contacts, targets, reachable, pivot, P, Rw, Q, D, IN, CH):
    """Animal b's frames of :func:`_evaluate`, FB frames at a time: the body and the leg chains
    frame by frame (branchy, scalar), then the bone rotations, quaternions and local transforms
    of the block joint by joint, across its frames (:func:`_rotations`). P (J, 3, FB), Rw
    (J, 9, FB), Q (J, 4, FB), D (FB,): the caller's scratch (so that borrowing it here is safe)
    for the block's world positions before travel, world rotations (row-major), world
    quaternions and travel; IN (N_IN * FB,) and CH (N_CH * FB,) for the leg chains' inputs and
    results, row k at k * FB (:func:`_hind_block`)."""
    rest, frames, L, lat, pole, offs, sc = (_borrowed(rest), _borrowed(frames), _borrowed(L), _borrowed(lat),
                                            _borrowed(pole), _borrowed(offs), _borrowed(sc))
    bx, bc, nx, nc, sx, scc = _borrowed(bx), _borrowed(bc), _borrowed(nx), _borrowed(nc), _borrowed(sx), _borrowed(scc)
    fx, fc, fk, pos, targets = _borrowed(fx), _borrowed(fc), _borrowed(fk), _borrowed(pos), _borrowed(targets)
    q_local, t_moving = _borrowed(q_local), _borrowed(t_moving)
    P, Rw, Q, D, IN, CH = _borrowed(P), _borrowed(Rw), _borrowed(Q), _borrowed(D), _borrowed(IN), _borrowed(CH)
    F = t.shape[1]
    I3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    d = sc[b, DUTY]
    flat = FLAT_AT * d if sc[b, HEEL_PITCH] > 0 else 0.0  # the carpus lock starts at foot-flat
    k_in = (_lock_stretch(b, 0, flat, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk),
            _lock_stretch(b, 1, flat, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk))
    k_out = (_lock_stretch(b, 0, d, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk),
             _lock_stretch(b, 1, d, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk))
    H = F // 2
    half = mirror and F % 2 == 0 and _mirrored(b, F, sc, fx, fc, fk) and _half_apart(t, b, H, sc[b, CADENCE])
    NF = H if half else F
    for f0 in range(0, NF, FB):
        n = min(FB, NF - f0)
        for i in range(n):
            f = f0 + i
            tt = t[b, f]
            u = np.mod(tt * sc[b, CADENCE], 1.0)
            dy = sc[b, SPEED] * tt if travel else 0.0
            D[i] = dy
            sac, spine, neck, R_tr, R_pe, R_neck, R_head, so_l, so_r = _body(b, u, rest, sc, bx, bc, nx, nc, sx, scc)
            head = _add(neck, _mv(R_neck, _off(rest, b, J_NECK, J_HEAD)))
            tail = _add(sac, _mv(R_tr, _off(rest, b, J_SACRUM, J_TAIL)))
            ss = _add(spine, _mv(R_tr, _off(rest, b, J_SPINE, J_STS)))
            _putP(pos, P, b, f, i, J_ROOT, (0.0, 0.0, 0.0), dy)
            _putP(pos, P, b, f, i, J_SACRUM, sac, dy)
            _putP(pos, P, b, f, i, J_PELVIS, sac, dy)
            _putP(pos, P, b, f, i, J_SPINE, spine, dy)
            _putP(pos, P, b, f, i, J_NECK, neck, dy)
            _putP(pos, P, b, f, i, J_HEAD, head, dy)
            _putP(pos, P, b, f, i, J_BRAIN, _add(head, _mv(R_head, _off(rest, b, J_HEAD, J_BRAIN))), dy)
            _putP(pos, P, b, f, i, J_SNOUT, _add(head, _mv(R_head, _off(rest, b, J_HEAD, J_SNOUT))), dy)
            _putP(pos, P, b, f, i, J_TAIL, tail, dy)
            _putP(pos, P, b, f, i, J_TAIL_END, _add(tail, _mv(R_tr, _off(rest, b, J_TAIL, J_TAIL_END))), dy)
            _putP(pos, P, b, f, i, J_STS, ss, dy)
            _putP(pos, P, b, f, i, J_STE, _add(ss, _mv(R_tr, _off(rest, b, J_STS, J_STE))), dy)
            _putR(Rw, J_ROOT, i, I3)
            _putR(Rw, J_SACRUM, i, R_tr)
            _putR(Rw, J_PELVIS, i, R_pe)
            _putR(Rw, J_NECK, i, R_neck)
            _putR(Rw, J_HEAD, i, R_head)
            # The leg chains' inputs, for the block's chain loops below (_hind_block, _fore_block).
            IN[I_SAC * FB + i], IN[(I_SAC + 1) * FB + i], IN[(I_SAC + 2) * FB + i] = sac
            IN[I_RPE * FB + i], IN[(I_RPE + 1) * FB + i], IN[(I_RPE + 2) * FB + i] = R_pe[0], R_pe[1], R_pe[2]
            IN[(I_RPE + 3) * FB + i], IN[(I_RPE + 4) * FB + i], IN[(I_RPE + 5) * FB + i] = R_pe[3], R_pe[4], R_pe[5]
            IN[(I_RPE + 6) * FB + i], IN[(I_RPE + 7) * FB + i], IN[(I_RPE + 8) * FB + i] = R_pe[6], R_pe[7], R_pe[8]
            IN[I_SP * FB + i], IN[(I_SP + 1) * FB + i], IN[(I_SP + 2) * FB + i] = spine
            IN[I_CT * FB + i], IN[I_ST * FB + i] = R_tr[4], R_tr[7]
            IN[I_SO * FB + i], IN[(I_SO + 1) * FB + i] = so_l, so_r
            for limb in range(2):
                for side in range(2):
                    foot = 2 * limb + side
                    w, tgt, pv, alpha, beta = _foot(b, limb, side, u, sc, offs, fx, fc, fk)
                    contacts[b, f, foot] = w < d
                    targets[b, f, foot, 0], targets[b, f, foot, 1], targets[b, f, foot, 2] = tgt[0], tgt[1] + dy, tgt[2]
                    pivot[b, f, foot] = pv
                    r = I_FEET + NI * foot
                    IN[r * FB + i], IN[(r + 1) * FB + i], IN[(r + 2) * FB + i] = tgt
                    IN[(r + 3) * FB + i], IN[(r + 4) * FB + i], IN[(r + 5) * FB + i] = alpha, beta, w
                    IN[(r + 6) * FB + i] = _carpus_strength(w, d, flat, k_in[side], k_out[side]) if limb == 1 else 0.0
        # The leg chains: the common case of every frame in one SIMD loop per leg, then the
        # frames it leaves (NaN) by the scalar chain, from the same inputs.
        for foot in range(4):
            limb, side = foot // 2, foot % 2
            r = I_FEET + NI * foot
            soft = sc[b, SOFT_H + limb]
            if limb == 0:
                _hind_block(b, side, n, r, IN, CH, sc, L, lat, pole, offs)
            else:
                _fore_block(b, side, n, r, IN, CH, sc, L, lat, pole, offs)
            for i in range(n):
                f = f0 + i
                dy = D[i]
                if CH[0 * FB + i] == CH[0 * FB + i]:
                    for k in range(5 + limb):
                        _putP(pos, P, b, f, i, HIND_IDX[side, k] if limb == 0 else FORE_IDX[side, k],
                              (CH[(3 * k) * FB + i], CH[(3 * k + 1) * FB + i], CH[(3 * k + 2) * FB + i]), dy)
                    if limb == 1:
                        for c in range(9):
                            Rw[FORE_IDX[side, 0], c, i] = CH[(18 + c) * FB + i]
                    reachable[b, f, foot] = True
                    continue
                tgt = (IN[r * FB + i], IN[(r + 1) * FB + i], IN[(r + 2) * FB + i])
                alpha, beta, w = IN[(r + 3) * FB + i], IN[(r + 4) * FB + i], IN[(r + 5) * FB + i]
                if limb == 0:
                    sac = (IN[I_SAC * FB + i], IN[(I_SAC + 1) * FB + i], IN[(I_SAC + 2) * FB + i])
                    R_pe = _rows9(IN, I_RPE, i)
                    hip, knee, ankle, mtp, toe, _, ok, _ = _hind_at(b, side, sac, R_pe, tgt, alpha, beta, sc, L,
                                                                      lat, pole, offs, True, soft, w, d)
                    pts = (hip, knee, ankle, mtp, toe)
                    for k in range(5):
                        _putP(pos, P, b, f, i, HIND_IDX[side, k], pts[k], dy)
                else:
                    spine = (IN[I_SP * FB + i], IN[(I_SP + 1) * FB + i], IN[(I_SP + 2) * FB + i])
                    ct, st = IN[I_CT * FB + i], IN[I_ST * FB + i]
                    R_tr = (1.0, 0.0, 0.0, 0.0, ct, -st, 0.0, st, ct)
                    so, lk = IN[(I_SO + side) * FB + i], IN[(r + 6) * FB + i]
                    scap, sh, el, wr, mc, tp, _, R_scap, ok, _ = _fore_at(b, side, spine, R_tr, so, tgt, alpha, beta,
                                                                          sc, L, lat, pole, offs, True, soft, w, d, lk,
                                                                          True)
                    pts = (scap, sh, el, wr, mc, tp)
                    for k in range(6):
                        _putP(pos, P, b, f, i, FORE_IDX[side, k], pts[k], dy)
                    _putR(Rw, FORE_IDX[side, 0], i, R_scap)
                reachable[b, f, foot] = ok
        _rotations(b, f0, n, frames, P, Rw, Q, D, q_local, t_moving)
    if half:
        _mirror_half(b, H, t, travel, sc, offs, pos, q_local, t_moving, contacts, targets, reachable, pivot)


@_jit
def _half_apart(t, b, H, cadence):
    """Frames H..2H-1 of animal b lie half a cycle after frames 0..H-1 (to HALF_CYCLE_TOL)."""
    for i in range(H):
        if not abs((t[b, i + H] - t[b, i]) * cadence - 0.5) <= HALF_CYCLE_TOL:
            return False
    return True


@_jit
def _mirror_half(b, H, t, travel, sc, offs, pos, q_local, t_moving, contacts, targets, reachable, pivot):
    """Frames H..2H-1 of animal b as the mirror images (x -> -x, left <-> right) of frames 0..H-1,
    moved forward by the travel in between: world positions, local quaternions (x y z w ->
    x -y -z w, the rotation mirrored), local translations and reachability. Contacts, pivots
    and foot targets are worked out at the frame's own phase (cheap, and a contact that starts
    or ends exactly at a frame then gets the same flag as the full evaluation: the mirrored
    side's phase can round the other way)."""
    speed = sc[b, SPEED] if travel else 0.0
    d = sc[b, DUTY]
    for i in range(H):
        f, g = i, i + H
        move = speed * t[b, g] - speed * t[b, f]
        for j in range(J):
            k = MIRROR_J[j]
            pos[b, g, j, 0] = 0.0 - pos[b, f, k, 0]
            pos[b, g, j, 1] = pos[b, f, k, 1] + move
            pos[b, g, j, 2] = pos[b, f, k, 2]
            q_local[b, g, j, 0] = q_local[b, f, k, 0]
            q_local[b, g, j, 1] = 0.0 - q_local[b, f, k, 1]
            q_local[b, g, j, 2] = 0.0 - q_local[b, f, k, 2]
            q_local[b, g, j, 3] = q_local[b, f, k, 3]
        for m in range(MIRROR_SLOT.shape[0]):
            k = MIRROR_SLOT[m]
            t_moving[b, g, m, 0] = 0.0 - t_moving[b, f, k, 0]
            t_moving[b, g, m, 1] = t_moving[b, f, k, 1] + (move if MOVING_ROOT[m] else 0.0)
            t_moving[b, g, m, 2] = t_moving[b, f, k, 2]
        u = np.mod(t[b, g] * sc[b, CADENCE], 1.0)
        dy = speed * t[b, g]
        for foot in range(4):
            limb, side = foot // 2, foot % 2
            w = np.mod(u - sc[b, PH_HL + foot], 1.0)
            tgt, _, pv = _target(b, limb, side, w, sc, offs)
            contacts[b, g, foot] = w < d
            targets[b, g, foot, 0], targets[b, g, foot, 1], targets[b, g, foot, 2] = tgt[0], tgt[1] + dy, tgt[2]
            pivot[b, g, foot] = pv
            reachable[b, g, foot] = reachable[b, f, foot ^ 1]


def _probe(sel, n, mirror, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk, need, low):
    """The reach/skull probe of generator._reach_deficit at phases k / n for animals ``sel``:
    row i (animal sel[i]) of need (A, 4) gets how far the pelvis (0) and the neck (1) must come
    down so that every hip -> ankle goal (shoulder -> wrist goal) is within the reach limit
    (maxima over sides and phases, may be negative), and (2, 3) 1.0 where a hind (fore) foot is
    out of reach at some phase even after the per-frame repair; low (A,) the lowest point of
    the skull.

    mirror: probe an animal whose walk is mirror-symmetric (:func:`_mirrored`) at the first
    half of the phases only: its right legs repeat the left ones half a cycle later, which is
    again one of the n phases, and its skull is as low half a cycle later, so the maxima over
    sides and phases and the low point are the same (to rounding, ~1e-15 m; the numpy
    generator probes every phase and the tests hold the two to 1e-12). The legs are probed
    as often as when both sides are probed at every phase with the left ones standing in for
    the right ones, the body half as often."""
    for i in prange(sel.shape[0]):
        nh, nf, hh, hf, lo = _probe_animal(sel[i], n, mirror, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc,
                                           fx, fc, fk)
        need[i, 0], need[i, 1], need[i, 2], need[i, 3] = nh, nf, hh, hf
        low[i] = lo


@_jit
def _probe_animal(b, n, mirror, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk):
    """Animal b's row of :func:`_probe`: needs (hind, fore), out-of-reach flags (hind, fore), low point."""
    rest, L, lat, pole, offs, sc = (_borrowed(rest), _borrowed(L), _borrowed(lat), _borrowed(pole), _borrowed(offs),
                                    _borrowed(sc))
    bx, bc, nx, nc, sx, scc = _borrowed(bx), _borrowed(bc), _borrowed(nx), _borrowed(nc), _borrowed(sx), _borrowed(scc)
    fx, fc, fk = _borrowed(fx), _borrowed(fc), _borrowed(fk)
    mirrored = mirror and _mirrored(b, n, sc, fx, fc, fk)
    m = n // 2 if mirrored else n
    nh, nf, hh, hf, lo = -np.inf, -np.inf, 0.0, 0.0, np.inf
    for k in range(m):
        r = _probe_at(b, k / n, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk)
        nh, nf = max(nh, r[0], r[1]), max(nf, r[2], r[3])
        lo = min(lo, r[4])
        hh, hf = max(hh, r[5], r[6]), max(hf, r[7], r[8])
    # Each foot again at EDGE_PHASES local phases just after its lift-off and just before its
    # touchdown (generator.edge_phases), where a leg can stretch for a few milliseconds between
    # two of the n phases. A mirrored walk's right feet repeat its left ones there too.
    d = sc[b, DUTY]
    for limb in range(2):
        for side in range(1 if mirrored else 2):
            for j in range(2 * EDGE_PHASES):
                u = np.mod(sc[b, PH_HL + 2 * limb + side] + _edge_w(d, j, n), 1.0)
                sac, spine, neck, R_tr, R_pe, R_neck, R_head, so_l, so_r = _body(b, u, rest, sc, bx, bc, nx, nc, sx,
                                                                                 scc)
                nd, x = _probe_foot(b, limb, side, u, sac, R_pe, spine, R_tr, so_l if side == 0 else so_r, sc, L, lat,
                                    pole, offs, fx, fc, fk)
                if limb == 0:
                    nh, hh = max(nh, nd), max(hh, x)
                else:
                    nf, hf = max(nf, nd), max(hf, x)
    return nh, nf, hh, hf, lo


@_jit
def _edge_w(d, j, n):
    """The local phase of a foot's j-th extra look in the probe (j < EDGE_PHASES just after its
    lift-off at duty factor d, then just before its touchdown; generator.edge_phases)."""
    k = j % EDGE_PHASES + 1
    return d + k / (EDGE_PHASES * n) if j < EDGE_PHASES else 1.0 - k / (EDGE_PHASES * n)


@_jit
def _half_cycle(b, sc):
    """Each right foot of animal b touches down exactly half a cycle after the left one
    (generator.half_cycle_apart)."""
    return sc[b, PH_HR] == np.mod(sc[b, PH_HL] + 0.5, 1.0) and sc[b, PH_FR] == np.mod(sc[b, PH_FL] + 0.5, 1.0)


@_jit
def _mirrored(b, n, sc, fx, fc, fk):
    """True when animal b's right legs repeat its left legs, mirrored, half a cycle later, at
    one of n probe phases: n even, each right foot's contact exactly half a cycle after the
    left's (:func:`_half_cycle`), and the same foot-angle keys on both sides (which the beta
    search then gives them; checked all the same, it is what the shortcut rests on). The rest of the walk is symmetric by construction: a mirrored rig, the
    same widths and heights for both sides, pelvis, neck and head bobbing with two equal ups
    half a cycle apart and a pelvis roll that changes sign, the scapulae on their own
    forelimb's timing."""
    if n % 2 != 0 or not _half_cycle(b, sc):
        return False
    for limb in range(2):
        for which in range(2):
            r = 8 * b + 4 * limb + 2 * which
            for k in range(fk[limb, which]):
                if fx[r, k] != fx[r + 1, k]:
                    return False
                for c in range(4):
                    if fc[r, k, c] != fc[r + 1, k, c]:
                        return False
    return True


@_jit
def _probe_at(b, u, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk):
    """At phase u: the girdle drop each foot needs (FEET order), the skull's low point, and for
    each foot 1.0 where it is out of reach even after the per-frame repair (else 0.0)."""
    sac, spine, neck, R_tr, R_pe, R_neck, R_head, so_l, so_r = _body(b, u, rest, sc, bx, bc, nx, nc, sx, scc)
    head = _add(neck, _mv(R_neck, _off(rest, b, J_NECK, J_HEAD)))
    lo = min(head[2], _add(head, _mv(R_head, _off(rest, b, J_HEAD, J_BRAIN)))[2])
    lo = min(lo, _add(head, _mv(R_head, _off(rest, b, J_HEAD, J_SNOUT)))[2])
    n0, x0 = _probe_foot(b, 0, 0, u, sac, R_pe, spine, R_tr, so_l, sc, L, lat, pole, offs, fx, fc, fk)
    n2, x2 = _probe_foot(b, 1, 0, u, sac, R_pe, spine, R_tr, so_l, sc, L, lat, pole, offs, fx, fc, fk)
    n1, x1 = _probe_foot(b, 0, 1, u, sac, R_pe, spine, R_tr, so_r, sc, L, lat, pole, offs, fx, fc, fk)
    n3, x3 = _probe_foot(b, 1, 1, u, sac, R_pe, spine, R_tr, so_r, sc, L, lat, pole, offs, fx, fc, fk)
    return n0, n1, n2, n3, lo, x0, x1, x2, x3


@_jit
def _probe_foot(b, limb, side, u, sac, R_pe, spine, R_tr, so, sc, L, lat, pole, offs, fx, fc, fk):
    """One foot of the probe: the girdle drop it needs, 1.0 where out of reach (else 0.0)."""
    _, tgt, _, alpha, beta = _foot(b, limb, side, u, sc, offs, fx, fc, fk)
    # A hard reach limit: the body comes down where a leg would need the repair (generator._limb_chain).
    if limb == 0:
        top, _, _, _, _, _, ok, goal = _hind_at(b, side, sac, R_pe, tgt, alpha, beta, sc, L, lat, pole, offs, True,
                                                0.0, 1.0, 0.0)
        return _need(top, goal, sc[b, LIM_H]), 0.0 if ok else 1.0
    _, top, _, _, _, _, _, _, ok, goal = _fore_at(b, side, spine, R_tr, so, tgt, alpha, beta, sc, L, lat, pole, offs,
                                                  True, 0.0, 1.0, 0.0, 0.0, False)
    return _need(top, goal, sc[b, LIM_F]), 0.0 if ok else 1.0


@_jit
def _need(top, end, reach):
    """Drop of the girdle point ``top`` that brings ``end`` within ``reach`` of it."""
    dx, dy = end[0] - top[0], end[1] - top[1]
    room = math.sqrt(max(reach * reach - (dx * dx + dy * dy), 0.0))
    return (top[2] - end[2]) - room


def _search_beta(limb, sel, wk, alpha, beta0, cand, order, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, out):
    """generator._search_beta for animals ``sel``: out[b, side, key] (key 0 contact, 1 release).

    Same choice as the numpy search over all candidates, with less work: the release key takes
    the first feasible candidate in ``order`` (by |offset|, then index: argmin's tie rule); the
    contact key prices every candidate from its foot chain's end (cheap: no knee, no turns) and
    runs the full feasibility checks in increasing cost (then index) until one passes."""
    for i in prange(sel.shape[0]):
        _search_beta_animal(sel[i], limb, wk, alpha, beta0, cand, order, rest, L, lat, pole, offs, sc, bx, bc, nx, nc,
                            sx, scc, out)


@_jit
def _search_beta_animal(b, limb, wk, alpha, beta0, cand, order, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc,
                        out):
    """Animal b's keys of :func:`_search_beta`: a mirror-symmetric walk (:func:`_half_cycle`)
    searches the left side and gives the right side the same keys (generator._search_beta)."""
    rest, L, lat, pole, offs, sc = (_borrowed(rest), _borrowed(L), _borrowed(lat), _borrowed(pole), _borrowed(offs),
                                    _borrowed(sc))
    bx, bc, nx, nc, sx, scc = _borrowed(bx), _borrowed(bc), _borrowed(nx), _borrowed(nc), _borrowed(sx), _borrowed(scc)
    C = cand.shape[0]
    cost = np.empty(C)
    sides = 1 if _half_cycle(b, sc) else 2
    for side in range(sides):
        for key in range(2):
            sac, spine, R_tr, R_pe, so, tgt = _key_pose(b, limb, side, wk[b, key], rest, sc, bx, bc, nx, nc, sx, scc,
                                                        offs)
            al = alpha[b, key]
            chosen = beta0[b, key]
            if key == 1:
                for c in order:
                    be = beta0[b, key] + cand[c]
                    if _feasible(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, be, sc, L, lat, pole, offs):
                        chosen = be
                        break
            else:
                top, base = _contact_base(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, L, lat, offs)
                chosen = _contact_key(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, beta0[b, key], top, base,
                                      cand, cost, sc, L, lat, pole, offs)
            out[b, side, key] = chosen
    if sides == 1:
        out[b, 1, 0], out[b, 1, 1] = out[b, 0, 0], out[b, 0, 1]


@_jit
def _key_pose(b, limb, side, wk, rest, sc, bx, bc, nx, nc, sx, scc, offs):
    """The body and the tip target at a key (local phase wk of the foot limb, side):
    sacrum, spine, R_trunk, R_pelvis, the side's scapula offset, the tip target."""
    u = np.mod(sc[b, PH_HL + 2 * limb + side] + wk, 1.0)
    sac, spine, _, R_tr, R_pe, _, _, so_l, so_r = _body(b, u, rest, sc, bx, bc, nx, nc, sx, scc)
    tgt, _, _ = _target(b, limb, side, wk, sc, offs)
    return sac, spine, R_tr, R_pe, so_l if side == 0 else so_r, tgt


@_jit
def _contact_key(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, b0, top, base, cand, cost, sc, L, lat, pole, offs):
    """The contact key's beta by the scalar search: every candidate priced from its foot
    chain's end (:func:`_contact_cost`), the full checks in increasing cost (then index) until
    one passes; b0 where none does. cost: (C,) scratch."""
    C = cand.shape[0]
    for c in range(C):
        cost[c] = _contact_cost(b, limb, side, top, base, R_tr, tgt, b0 + cand[c], sc, L, lat, offs)
    for _ in range(C):
        best, c = np.inf, -1
        for cc in range(C):
            if cost[cc] < best:
                best, c = cost[cc], cc
        if c < 0:
            break
        be = b0 + cand[c]
        if _feasible(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, be, sc, L, lat, pole, offs):
            return be
        cost[c] = np.inf
    return b0


@_jit
def _contact_base(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, L, lat, offs):
    """What every beta candidate of a contact key shares: the girdle point (hip / scapula_end)
    and the joint the candidate bone turns about (MTP / MCP), placed from the tip by alpha."""
    if limb == 0:
        top = _add(sac, _mv(R_pe, _v3(offs, b, 0, side)))
        return top, _sub(tgt, _mul(_dir(al, lat[b, 0, side, 0]), L[b, 0, 3]))
    o = _v3(offs, b, 1, side)
    top = _add(spine, _mv(R_tr, (o[0], o[1], o[2] + so)))
    return top, _sub(tgt, _mul(_dir(al, lat[b, 1, side, 0]), L[b, 1, 4]))


@_jit
def _contact_cost(b, limb, side, top, base, R_tr, tgt, be, sc, L, lat, offs):
    """Distance of a candidate's key triangle from the rest triangle, +inf where the reach or
    the angle range already rule it out (the remaining checks need the knee / elbow); top and
    base from :func:`_contact_base`."""
    if not ((be > math.radians(1)) and (be < math.radians(179))):
        return np.inf
    if limb == 0:
        Lb = _lens(L, b, 0)
        ankle = _two_bone_end(top, _sub(base, _mul(_dir(be, lat[b, 0, side, 1]), Lb[2])), Lb[0], Lb[1])
        dist = _norm(_sub(ankle, top))
        if not dist <= sc[b, LIM_H]:
            return np.inf
        return (dist - sc[b, TRI_H0]) ** 2 + (_norm(_sub(tgt, ankle)) - sc[b, TRI_H1]) ** 2
    Lb = _lens(L, b, 1)
    wrist = _sub(base, _mul(_dir(be, lat[b, 1, side, 1]), Lb[3]))
    sw = _below(_mtv(R_tr, _sub(wrist, top)))
    R_scap = _mm(R_tr, _rx(-sc[b, SCAP_SWING] * (sw - sc[b, SWING_REST])))
    sh = _add(top, _mv(R_scap, _v3(offs, b, 2, side)))
    wr = _two_bone_end(sh, wrist, Lb[1], Lb[2])
    if not _norm(_sub(wr, sh)) <= sc[b, LIM_F]:
        return np.inf
    return (_norm(_sub(wr, top)) - sc[b, TRI_F0]) ** 2 + (_norm(_sub(tgt, wr)) - sc[b, TRI_F1]) ** 2


@_jit
def _feasible(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, be, sc, L, lat, pole, offs):
    """A beta candidate at a key: reachable, not hyperextended, forelimb arc convex and carpus
    not past its lock (generator._search_beta's ``ok``)."""
    if limb == 0:
        hip, knee, ankle, mtp, toe, _, _, _ = _hind_at(b, side, sac, R_pe, tgt, al, be, sc, L, lat, pole, offs, False,
                                                       0.0, 1.0, 0.0)
        ok = _norm(_sub(ankle, hip)) <= sc[b, LIM_H]
        tk = _turn(_sub(knee, hip), _sub(ankle, knee))
        ta = _turn(_sub(ankle, knee), _sub(mtp, ankle))
        ok = ok and (_unwrap(tk, sc[b, RB0]) * sc[b, BS0] > BEND_MARGIN)
        ok = ok and (_unwrap(ta, sc[b, RB1]) * sc[b, BS1] > BEND_MARGIN)
    else:
        scap, sh, el, wr, mc, tp, _, _, _, _ = _fore_at(b, side, spine, R_tr, so, tgt, al, be, sc, L, lat, pole, offs,
                                                        False, 0.0, 1.0, 0.0, 0.0, False)
        ok = _norm(_sub(wr, sh)) <= sc[b, LIM_F]
        ts = _turn(_sub(sh, scap), _sub(el, sh))
        e = _sub(wr, el)
        te = _turn(_sub(el, sh), e)
        ok = ok and (_unwrap(ts, sc[b, RB2]) * sc[b, BS2] > BEND_MARGIN)
        ok = ok and (_unwrap(te, sc[b, RB3]) * sc[b, BS3] > BEND_MARGIN)
        m = _sub(mc, wr)
        fv = _sub(tp, mc)
        close = _sub(el, tp)
        c0, c1, c2, c3 = _turn(e, m), _turn(m, fv), _turn(fv, close), _turn(close, e)
        tol = math.radians(2.0)
        convex = ((c0 >= -tol and c1 >= -tol and c2 >= -tol and c3 >= -tol)
                  or (c0 <= tol and c1 <= tol and c2 <= tol and c3 <= tol))
        wt = _unwrap(c0, sc[b, REST_WRIST])
        ok = ok and convex and (wt <= sc[b, REST_WRIST] + WRIST_LOCK)
    return ok and (be > math.radians(1)) and (be < math.radians(179))


# =========================================================================== the vectorised probe
# The reach/skull probe of :func:`_probe`, laid out for SIMD (:func:`_vprobe`).
#
# The scalar probe walks one phase at a time through the body, the four feet and their leg
# chains: code full of branches and libm calls, which LLVM cannot vectorise. Here one animal's
# phases are arrays (structure of arrays), and each stage (the body's interpolants, the
# trunk, each foot's target and angles, each leg chain) is a loop over those arrays of
# straight-line arithmetic with selects instead of branches, and sine, cosine and arctangent
# as polynomials (:func:`_sincos`, :func:`_atan2`), so that LLVM turns the loops into vector
# code (AVX2 / AVX-512 where the processor has them).
#
# Only the common case of a leg chain is done that way: a leg within its reach, no reach repair
# and (hind) no bend-margin round. A phase where a chain comes within a guard band of any of
# those cases (about 3 % of them in random animals) is worked out again by the scalar chain
# (:func:`_hind_at` / :func:`_fore_at`), which decides for itself. The result is the scalar
# probe's to rounding (about 1e-15 m; the polynomials are within a few ulp of libm); tests hold
# the two to 1e-12 m and the same flags.

# ---------------------------------------------------------------- polynomial sin, cos, atan2
# sin and cos from one reduction x = k pi/2 + r, |r| <= pi/4: pi/2 in three parts (the first
# with 33 significant bits, so k * PIO2_1 is exact for |k| < 2**20), Taylor series to r**17
# and r**16 (truncation below 1e-19). Within a few ulp of libm for |x| < 1e5.
TWO_OVER_PI = 2.0 / math.pi
PIO2_1, PIO2_2, PIO2_3 = 1.5707963267341256, 6.077100506303966e-11, 2.0222662487959506e-21
S3, S5, S7, S9 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
S11, S13, S15, S17 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0, 1.0 / 355687428096000.0
C2, C4, C6, C8 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0
C10, C12, C14, C16 = -1.0 / 3628800.0, 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0
# atan(z) = z f(z**2) for |z| <= tan(pi/8): f as a degree-11 polynomial, interpolating f at the
# 12 Chebyshev nodes of [0, tan(pi/8)**2] (computed with mpmath at 50 digits; relative error of
# the rounded coefficients below 5e-18).
AT = (1.0, -0.3333333333333312, 0.19999999999940893, -0.14285714279250245, 0.11111110744919658,
      -0.09090896809064027, 0.07692045330902225, -0.06662951813629191, 0.05846878297330872,
      -0.05035102456601552, 0.03796525745386593, -0.017805397205419446)
AT0, AT1, AT2, AT3, AT4, AT5, AT6, AT7, AT8, AT9, AT10, AT11 = AT
TAN_PI_8 = math.tan(math.pi / 8)
PI, PI_2, PI_4 = math.pi, math.pi / 2, math.pi / 4
TWO_PI = 2 * math.pi
#: Guard bands: a chain this close (relative) to a reach limit, or a hock this close (rad) to
#: its bend margin or its unwrap's seam, is left to the scalar chain.
GUARD_REL = 1e-9
GUARD_ANGLE = 1e-9
#: ... and a cross or dot product of two limb bones (m**2) this close to its test's bound.
GUARD_CROSS = 1e-12


@_jin
def _sincos(x):
    k = np.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + r * (z * (S3 + z * (S5 + z * (S7 + z * (S9 + z * (S11 + z * (S13 + z * (S15 + z * S17))))))))
    s = r if z == 0.0 else s  # sin(-0) = -0 (the sum above gives +0)
    c = 1.0 + z * (C2 + z * (C4 + z * (C6 + z * (C8 + z * (C10 + z * (C12 + z * (C14 + z * C16)))))))
    q = k - 4.0 * np.floor(k * 0.25)  # quadrant 0..3
    odd = (q == 1.0) or (q == 3.0)
    a = c if odd else s
    bb = s if odd else c
    sn = -a if q >= 2.0 else a
    cs = -bb if (q == 1.0 or q == 2.0) else bb
    return sn, cs


@_jin
def _atan2(y, x):
    ax, ay = abs(x), abs(y)
    hi = max(ax, ay)
    lo = min(ax, ay)
    t = lo / hi
    t = 0.0 if hi == 0.0 else t
    big = t > TAN_PI_8
    zb = (t - 1.0) / (t + 1.0)
    z = zb if big else t
    s = z * z
    p = AT0 + s * (AT1 + s * (AT2 + s * (AT3 + s * (AT4 + s * (AT5 + s * (AT6 + s * (AT7 + s * (AT8 + s * (
        AT9 + s * (AT10 + s * AT11))))))))))
    r = z * p
    r = r + PI_4 if big else r
    r = PI_2 - r if ay > ax else r
    r = PI - r if math.copysign(1.0, x) < 0.0 else r
    return math.copysign(r, y)


@_jit
def sincos(x, s, c):
    """The polynomial sine and cosine of x (N,) into s, c (for the tests)."""
    for i in range(x.shape[0]):
        s[i], c[i] = _sincos(x[i])


@_jit
def atan2(y, x, out):
    """The polynomial atan2 of y, x (N,) into out (for the tests)."""
    for i in range(x.shape[0]):
        out[i] = _atan2(y[i], x[i])


# ---------------------------------------------------------------- interpolants over arrays
@_jin
def _lookup(x, r, K, u, P, kk, ss):
    """kk[:P], ss[:P]: interval and local s of phases u[:P] (in [0, 1)) on the periodic knots
    x[r, :K] (``_knot``, the same numbers)."""
    for p in range(P):
        kk[p] = -1
    for i in range(K):
        xi = x[r, i]
        for p in range(P):
            kk[p] += 1 if u[p] >= xi else 0
    for p in range(P):
        k = kk[p]
        k = K - 1 if k < 0 else k
        x0 = x[r, k]
        last = k >= K - 1
        xn = x[r, 0 if last else k + 1] + (1.0 if last else 0.0)
        h = xn - x0
        uu = u[p] + 1.0 if u[p] < x0 else u[p]
        kk[p] = k
        ss[p] = (uu - x0) / h


# ---------------------------------------------------------------- the probe
def _vprobe(sel, n, mirror, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk, need, low):
    """``_probe`` (same arguments, same results to rounding), vectorised over each
    animal's phases."""
    for i in prange(sel.shape[0]):
        nh, nf, hh, hf, lo = _vprobe_animal(sel[i], n, mirror, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc,
                                            fx, fc, fk)
        need[i, 0], need[i, 1], need[i, 2], need[i, 3] = nh, nf, hh, hf
        low[i] = lo


# Rows of the body scratch (B_*) and of a foot's (F_*).
B_U, B_SACZ, B_CT, B_ST, B_CR, B_SR, B_SPX, B_SPY, B_SPZ, B_SOL, B_SOR, B_LOW, B_S = range(13)
NB_ROWS = 13
F_W, F_X, F_Y, F_Z, F_AL, F_BE, F_S, F_PITCH = range(8)
NF_ROWS = 8


@_jit
def _vprobe_animal(b, n, mirror, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, fx, fc, fk):
    """Animal b's row of :func:`_vprobe`: needs (hind, fore), out-of-reach flags, low point."""
    rest, L, lat, pole, offs, sc = (_borrowed(rest), _borrowed(L), _borrowed(lat), _borrowed(pole), _borrowed(offs),
                                    _borrowed(sc))
    bx, bc, nx, nc, sx, scc = _borrowed(bx), _borrowed(bc), _borrowed(nx), _borrowed(nc), _borrowed(sx), _borrowed(scc)
    fx, fc, fk = _borrowed(fx), _borrowed(fc), _borrowed(fk)
    mirrored = mirror and _mirrored(b, n, sc, fx, fc, fk)
    m = n // 2 if mirrored else n
    se = 1 if mirrored else 2  # sides probed at their edge phases
    E = EDGE_PHASES
    P = m + 2 * 2 * E * se
    Q = m + 2 * E
    body = np.empty((NB_ROWS, P))
    kk = np.empty(P, np.int64)
    foot = np.empty((NF_ROWS, Q))
    res = np.empty(Q)  # a chain's girdle drop, NaN where the scalar chain must work it out
    # Phases: k / n, then each (limb, side)'s 2 E edge phases (_kernels._probe_animal).
    u = body[B_U]
    d = sc[b, DUTY]
    for k in range(m):
        u[k] = k / n
    for limb in range(2):
        for side in range(se):
            base = m + 2 * E * (limb * se + side)
            ph = sc[b, PH_HL + 2 * limb + side]
            for j in range(2 * E):
                x = ph + _edge_w(d, j, n)
                u[base + j] = x - np.floor(x)
    _body_soa(b, P, m, body, kk, rest, sc, bx, bc, nx, nc, sx, scc)
    lo = np.inf
    for p in range(m):
        lo = min(lo, body[B_LOW, p])
    nh, nf, hh, hf = -np.inf, -np.inf, 0.0, 0.0
    for limb in range(2):
        for side in range(2):
            q_n = Q if side < se else m
            base = m + 2 * E * (limb * se + side)
            eo = base - m  # lane q >= m looks at body phase q + eo
            _foot_soa(b, limb, side, q_n, m, eo, body, foot, kk, sc, offs, fx, fc, fk)
            if limb == 0:
                _hind_soa(b, side, q_n, m, eo, body, foot, res, rest, sc, L, lat, pole, offs)
            else:
                _fore_soa(b, side, q_n, m, eo, body, foot, res, sc, L, lat, pole, offs)
            for q in range(q_n):
                p = q if q < m else q + eo
                tgt = (foot[F_X, q], foot[F_Y, q], foot[F_Z, q])
                if not res[q] == res[q]:  # NaN: the scalar chain's
                    ct, st = body[B_CT, p], body[B_ST, p]
                    R_tr = (1.0, 0.0, 0.0, 0.0, ct, -st, 0.0, st, ct)
                    if limb == 0:
                        cr, sr = body[B_CR, p], body[B_SR, p]
                        R_pe = _mm(R_tr, (cr, 0.0, sr, 0.0, 1.0, 0.0, -sr, 0.0, cr))
                        sac = (rest[b, J_SACRUM, 0], rest[b, J_SACRUM, 1], body[B_SACZ, p])
                        top, _, _, _, _, _, ok, goal = _hind_at(b, side, sac, R_pe, tgt, foot[F_AL, q], foot[F_BE, q],
                                                                sc, L, lat, pole, offs, True, 0.0, 1.0, 0.0)
                        nd = _need(top, goal, sc[b, LIM_H])
                    else:
                        spine = (body[B_SPX, p], body[B_SPY, p], body[B_SPZ, p])
                        so = body[B_SOL, p] if side == 0 else body[B_SOR, p]
                        _, top, _, _, _, _, _, _, ok, goal = _fore_at(b, side, spine, R_tr, so, tgt, foot[F_AL, q],
                                                                      foot[F_BE, q], sc, L, lat, pole, offs, True, 0.0,
                                                                      1.0, 0.0, 0.0, False)
                        nd = _need(top, goal, sc[b, LIM_F])
                    x = 0.0 if ok else 1.0
                else:
                    nd, x = res[q], 0.0
                if limb == 0:
                    nh, hh = max(nh, nd), max(hh, x)
                else:
                    nf, hf = max(nf, nd), max(hf, x)
    return nh, nf, hh, hf, lo


@_jin
def _body_soa(b, P, m, body, kk, rest, sc, bx, bc, nx, nc, sx, scc):
    """``_body`` at the phases body[B_U, :P] into the rows of body: sacrum height,
    trunk pitch (cos, sin), pelvis roll (cos, sin), spine, scapula offsets (l, r) and (first
    m phases) the skull's low point."""
    u, ss = body[B_U], body[B_S]
    _lookup(bx, b, 4, u, P, kk, ss)
    for p in range(P):  # pelvis z, roll, head z (kept in the rows they make room in)
        r = 4 * b + kk[p]
        body[B_SACZ, p] = _cubic(bc, r, 0, ss[p])
        body[B_CR, p] = _cubic(bc, r, 1, ss[p])
        body[B_LOW, p] = _cubic(bc, r, 2, ss[p])
    _lookup(nx, b, 4, u, P, kk, ss)
    for p in range(P):  # neck z
        body[B_ST, p] = _cubic(nc, b, kk[p], ss[p])
    sac0x, sac0y, sac0z = rest[b, J_SACRUM, 0], rest[b, J_SACRUM, 1], rest[b, J_SACRUM, 2]
    o_ny, o_nz = rest[b, J_NECK, 1] - sac0y, rest[b, J_NECK, 2] - sac0z
    dz0 = rest[b, J_NECK, 2] - sac0z
    sp_off = _off(rest, b, J_SACRUM, J_SPINE)
    nk_off = _off(rest, b, J_SPINE, J_NECK)
    cerv = _off(rest, b, J_NECK, J_HEAD)
    o_brain, o_snout = _off(rest, b, J_HEAD, J_BRAIN), _off(rest, b, J_HEAD, J_SNOUT)
    head0z = rest[b, J_HEAD, 2]
    hp_c, hp_s = sc[b, HP_COS], sc[b, HP_SIN]
    for p in range(P):
        pz, roll, hz, nz = body[B_SACZ, p], body[B_CR, p], body[B_LOW, p], body[B_ST, p]
        ct, st = _pitch_cs(o_ny, o_nz, dz0 + nz - pz)
        R_tr = (1.0, 0.0, 0.0, 0.0, ct, -st, 0.0, st, ct)
        sr, cr = _sincos(roll)
        sac = (sac0x, sac0y, sac0z + pz)
        spine = _add(sac, _mv(R_tr, sp_off))
        neck = _add(spine, _mv(R_tr, nk_off))
        cn, sn = _pitch_cs(cerv[1], cerv[2], head0z + hz - neck[2])
        R_neck = (1.0, 0.0, 0.0, 0.0, cn, -sn, 0.0, sn, cn)
        R_head = _mm(R_neck, (1.0, 0.0, 0.0, 0.0, hp_c, -hp_s, 0.0, hp_s, hp_c))
        head = _add(neck, _mv(R_neck, cerv))
        lo = min(head[2], _add(head, _mv(R_head, o_brain))[2])
        body[B_LOW, p] = min(lo, _add(head, _mv(R_head, o_snout))[2])
        body[B_SACZ, p] = sac[2]
        body[B_CT, p], body[B_ST, p], body[B_CR, p], body[B_SR, p] = ct, st, cr, sr
        body[B_SPX, p], body[B_SPY, p], body[B_SPZ, p] = spine
    for side in range(2):
        row = B_SOL + side
        _lookup(sx, 2 * b + side, 3, u, P, kk, ss)
        for p in range(P):
            body[row, p] = _cubic(scc, 2 * b + side, kk[p], ss[p])


@_jin
def _foot_soa(b, limb, side, Q, m, eo, body, foot, kk, sc, offs, fx, fc, fk):
    """``_foot`` (its target, pitch and foot angles) into the rows of foot, lane q at
    the body phase q (q < m) or q + eo (the edge phases)."""
    ph = sc[b, PH_HL + 2 * limb + side]
    u = body[B_U]
    for seg in range(2):
        q0, q1, off = (0, m, 0) if seg == 0 else (m, Q, eo)
        for q in range(q0, q1):
            x = u[q + off] - ph
            foot[F_W, q] = x - np.floor(x)
    d = sc[b, DUTY]
    stride = sc[b, STRIDE]
    s = sc[b, CENTRE_H + limb]
    h = sc[b, HEIGHT_H + limb]
    centre = 0.0 if limb == 0 else sc[b, SHOULDER_Y]
    D = d * stride
    yc = centre + D * (0.5 + s)
    yr = centre + D * (-0.5 + s)
    yl = yr + 0.2 * stride
    v_sw = -D / d * (1 - d)
    # The swing paths' keys (_kernels._path3 / _path4): per segment its start and end value
    # and slopes (times the segment's length), its start and length.
    k1 = 1.0 / 3.0
    k2 = 0.6 if limb == 1 else 1.0
    if limb == 0:
        h0, h1, h2 = k1, 1.0 - k1, 1.0
        my1 = _fc_slope(h0, h1, (yl - yr) / h0, (yc - yl) / h1)
        mz1 = _fc_slope(h0, h1, (h - 0.0 * h) / h0, (0.0 * h - h) / h1)
        y0, y1, y2, y3 = yr, yl, yc, yc
        z0, z1, z2, z3 = 0.0 * h, h, 0.0 * h, 0.0 * h
        my2, mz2 = v_sw, 0.0 * v_sw  # the end slope (m2 of _path3)
        my3, mz3 = v_sw, 0.0 * v_sw
    else:
        h0, h1, h2 = k1, k2 - k1, 1.0 - k2
        y0, y1, y2, y3 = yr, yl, yl + 0.85 * (yc - yl), yc
        z0, z1, z2, z3 = 0.0 * h, h, 0.55 * h, 0.0 * h
        my1 = _fc_slope(h0, h1, (y1 - y0) / h0, (y2 - y1) / h1)
        my2 = _fc_slope(h1, h2, (y2 - y1) / h1, (y3 - y2) / h2)
        mz1 = _fc_slope(h0, h1, (z1 - z0) / h0, (z2 - z1) / h1)
        mz2 = _fc_slope(h1, h2, (z2 - z1) / h1, (z3 - z2) / h2)
        my3, mz3 = v_sw, 0.0 * v_sw
    my0, mz0 = v_sw, 0.0 * v_sw
    xw = (-1.0 if side == 0 else 1.0) * sc[b, WIDTH_H + limb]
    hp = sc[b, HEEL_PITCH]
    for q in range(Q):
        w = foot[F_W, q]
        sw = min(max((w - d) / (1 - d), 0.0), 1.0)
        # segment of the swing path (path3: 0 below k1, else 1; path4: 0, 1, 2 at k1, k2)
        if limb == 0:
            g1 = sw >= k1
            loc = (sw - k1) / h1 if g1 else sw / h0
            ya, yb = (y1, y2) if g1 else (y0, y1)
            ma, mb = (my1 * h1, my2 * h1) if g1 else (my0 * h0, my1 * h0)
            za, zb = (z1, z2) if g1 else (z0, z1)
            na, nb = (mz1 * h1, mz2 * h1) if g1 else (mz0 * h0, mz1 * h0)
        else:
            g2 = sw >= k2
            g1 = (sw >= k1) and not g2
            loc = (sw - k2) / h2 if g2 else ((sw - k1) / h1 if g1 else sw / h0)
            ya = y2 if g2 else (y1 if g1 else y0)
            yb = y3 if g2 else (y2 if g1 else y1)
            ma = my2 * h2 if g2 else (my1 * h1 if g1 else my0 * h0)
            mb = my3 * h2 if g2 else (my2 * h1 if g1 else my1 * h0)
            za = z2 if g2 else (z1 if g1 else z0)
            zb = z3 if g2 else (z2 if g1 else z1)
            na = mz2 * h2 if g2 else (mz1 * h1 if g1 else mz0 * h0)
            nb = mz3 * h2 if g2 else (mz2 * h1 if g1 else mz1 * h0)
        loc = min(max(loc, 0.0), 1.0)
        stance = w < d
        y = yc - (w / d) * D if stance else _hermite(loc, ya, yb, ma, mb)
        z = 0.0 if stance else max(_hermite(loc, za, zb, na, nb), 0.0)
        if w < FLAT_AT * d:
            f = 1.0 - _smooth_v(w / (FLAT_AT * d))
        elif w > 1.0 - PRE_LAND:
            f = _smooth_v((w - (1.0 - PRE_LAND)) / PRE_LAND)
        else:
            f = 0.0
        foot[F_X, q], foot[F_Y, q], foot[F_Z, q] = xw, y, z
        foot[F_PITCH, q] = hp * f
    if hp > 0:  # plantigrade heel strike: the foot turned about its heel
        heel_off = (offs[b, 3 + limb, side, 0], offs[b, 3 + limb, side, 1], offs[b, 3 + limb, side, 2])
        for q in range(Q):
            tgt = (foot[F_X, q], foot[F_Y, q], foot[F_Z, q])
            heel = _add(tgt, heel_off)
            sp, cp = _sincos(foot[F_PITCH, q])
            tgt = _add(heel, _mv((1.0, 0.0, 0.0, 0.0, cp, -sp, 0.0, sp, cp), _sub(tgt, heel)))
            foot[F_X, q], foot[F_Y, q], foot[F_Z, q] = tgt
    for which in range(2):
        r = 8 * b + 4 * limb + 2 * which + side
        _lookup(fx, r, fk[limb, which], foot[F_W], Q, kk, foot[F_S])
        row = F_AL + which
        for q in range(Q):
            foot[row, q] = _cubic(fc, r, kk[q], foot[F_S, q]) - foot[F_PITCH, q]


@_jin
def _smooth_v(s):
    s = min(max(s, 0.0), 1.0)
    return s * s * (3 - 2 * s)


@_jin
def _hind_soa(b, side, Q, m, eo, body, foot, res, rest, sc, L, lat, pole, offs):
    """The hind chain of ``_probe_foot`` where it takes no repair: the girdle drop
    into res, NaN where the scalar chain must work it out (near or past the
    reach, the hock near its bend margin or its unwrap's seam, a degenerate pole)."""
    oh = (offs[b, 0, side, 0], offs[b, 0, side, 1], offs[b, 0, side, 2])
    p0 = (pole[b, 0, side, 0], pole[b, 0, side, 1], pole[b, 0, side, 2])
    L0, L1, L2, L3 = L[b, 0, 0], L[b, 0, 1], L[b, 0, 2], L[b, 0, 3]
    lt, lm = lat[b, 0, side, 0], lat[b, 0, side, 1]
    s_t, s_m = math.sqrt(max(0.0, 1.0 - lt * lt)), math.sqrt(max(0.0, 1.0 - lm * lm))
    reach = REACH * (L0 + L1)
    hi_d, lo_d = reach * (1.0 - GUARD_REL), abs(L0 - L1) * (1.0 + GUARD_REL)
    ankle_rest = sc[b, RB1]
    sign = 1.0 if ankle_rest >= 0 else -1.0
    lim = sc[b, LIM_H]
    sac0x, sac0y = rest[b, J_SACRUM, 0], rest[b, J_SACRUM, 1]
    for seg in range(2):
        q0, q1, off = (0, m, 0) if seg == 0 else (m, Q, eo)
        for q in range(q0, q1):
            p = q + off
            ct, st, cr, sr = body[B_CT, p], body[B_ST, p], body[B_CR, p], body[B_SR, p]
            R_pe = _mm((1.0, 0.0, 0.0, 0.0, ct, -st, 0.0, st, ct), (cr, 0.0, sr, 0.0, 1.0, 0.0, -sr, 0.0, cr))
            hip = _add((sac0x, sac0y, body[B_SACZ, p]), _mv(R_pe, oh))
            pl = _mv(R_pe, p0)
            toe = (foot[F_X, q], foot[F_Y, q], foot[F_Z, q])
            mtp = _bone_v(toe, foot[F_AL, q], lt, s_t, L3)
            ankle = _bone_v(mtp, foot[F_BE, q], lm, s_m, L2)
            knee, end, dd, wn = _ik_v(hip, ankle, L0, L1, pl)
            bend, seam = _unwrap_v(_atan2(-(end[2] - knee[2]), end[1] - knee[1]) - foot[F_BE, q], ankle_rest)
            slow = ((dd > hi_d) or (dd < lo_d) or (wn <= 1e-6) or (sign * bend < BEND_MARGIN + GUARD_ANGLE)
                    or (seam < GUARD_ANGLE))
            res[q] = np.nan if slow else _need(hip, ankle, lim)


@_jin
def _fore_soa(b, side, Q, m, eo, body, foot, res, sc, L, lat, pole, offs):
    """The fore chain of ``_probe_foot`` where it takes no repair (the probe's chain has
    no carpus lock and no shoulder guard, and its IK only tells whether the wrist is in reach):
    the girdle drop into res, NaN where the scalar chain must work it out (one output array: LLVM
    did not vectorise the loop writing two rows of one)."""
    o = (offs[b, 1, side, 0], offs[b, 1, side, 1], offs[b, 1, side, 2])
    sv = (offs[b, 2, side, 0], offs[b, 2, side, 1], offs[b, 2, side, 2])
    L1, L2, L3, L4 = L[b, 1, 1], L[b, 1, 2], L[b, 1, 3], L[b, 1, 4]
    lf, lm = lat[b, 1, side, 0], lat[b, 1, side, 1]
    s_f, s_m = math.sqrt(max(0.0, 1.0 - lf * lf)), math.sqrt(max(0.0, 1.0 - lm * lm))
    reach = REACH * (L1 + L2)
    hi_d, lo_d = reach * (1.0 - GUARD_REL), abs(L1 - L2) * (1.0 + GUARD_REL)
    swing_rest, k_swing = sc[b, SWING_REST], sc[b, SCAP_SWING]
    lim = sc[b, LIM_F]
    so_row = B_SOL + side
    for seg in range(2):
        q0, q1, off = (0, m, 0) if seg == 0 else (m, Q, eo)
        for q in range(q0, q1):
            p = q + off
            ct, st = body[B_CT, p], body[B_ST, p]
            R_tr = (1.0, 0.0, 0.0, 0.0, ct, -st, 0.0, st, ct)
            spine = (body[B_SPX, p], body[B_SPY, p], body[B_SPZ, p])
            scap = _add(spine, _mv(R_tr, (o[0], o[1], o[2] + body[so_row, p])))
            tip = (foot[F_X, q], foot[F_Y, q], foot[F_Z, q])
            mcp = _bone_v(tip, foot[F_AL, q], lf, s_f, L4)
            wrist = _bone_v(mcp, foot[F_BE, q], lm, s_m, L3)
            _, _, shoulder = _swing_v(R_tr, scap, wrist, k_swing, swing_rest, sv)
            dd = _norm(_sub(wrist, shoulder))
            res[q] = np.nan if (dd > hi_d or dd < lo_d) else _need(shoulder, wrist, lim)



# =========================================================================== the vectorised beta search
# generator._search_beta with every candidate of a key in one SIMD loop (:func:`_vsearch_beta`):
# the scalar search (:func:`_search_beta`) prices the contact key's candidates and then runs
# the full feasibility checks one candidate at a time (in increasing cost, or for the release
# key by |offset|) until one passes, about 30-60 chains per animal. Here each key's candidates
# are lanes: one loop works out every candidate's chain (no repairs: the keys' chains have
# none), its checks and, at the contact key, its cost, into one value per candidate (the cost
# or +inf at the contact key, 1.0 or 0.0 at the release key). A candidate within a guard band
# of a check's bound (reach, bend margins, the arc's convexity, the carpus lock, an unwrap's
# seam) or whose IK clamps gets NaN and is checked by the scalar code; a contact key whose two
# best costs lie within 1e-9 (relative) of each other is searched by the scalar code. The chosen
# candidates are then the scalar search's (tested: every key of random animals the same).


@_jin
def _turn_v(a, b):
    """_turn with the polynomial atan2."""
    return _atan2(a[1] * b[2] - a[2] * b[1], a[1] * b[1] + a[2] * b[2])


@_jin
def _unwrap_v(turn, rest):
    """_unwrap through floor instead of fmod, and the argument's distance (in turns) from the
    seam where the two can differ by a turn."""
    a = (turn - rest + np.pi) / TWO_PI
    fr = a - np.floor(a)
    return rest + fr * TWO_PI - np.pi, min(fr, 1.0 - fr)


@_jin
def _bone_v(end, angle, lat, s, length):
    """The joint a bone of ``length`` hangs ``end`` from, the bone at ``angle`` below horizontal
    with lateral part lat (s = sqrt(1 - lat**2)): ``_sub(end, _mul(_dir(angle, lat), length))``
    with the polynomial sine and cosine."""
    sn, cs = _sincos(angle)
    return _sub(end, _mul((lat, s * cs, -s * sn), length))


@_jin
def _swing_v(R_tr, scap, wrist, k_swing, swing_rest, sv):
    """The scapula swing of _fore_chain for a wrist: the wrist from the scapula's top in the
    thorax frame, the scapula's rotation and the shoulder."""
    v = _mtv(R_tr, _sub(wrist, scap))
    sp, cp = _sincos(-k_swing * (_atan2(-v[2], v[1]) - swing_rest))
    R_scap = _mm(R_tr, (1.0, 0.0, 0.0, 0.0, cp, -sp, 0.0, sp, cp))
    return v, R_scap, _add(scap, _mv(R_scap, sv))


@_jin
def _ik_v(root, target, l1, l2, pole):
    """_two_bone for a target that is within reach (the caller checks d against dmin / dmax):
    joint, end, d, |pole across the line|."""
    v = _sub(target, root)
    d = _norm(v)
    n_ = max(d, EPS)
    un = (v[0] / n_, v[1] / n_, v[2] / n_)
    pu = _dot(pole, un)
    wv = (pole[0] - pu * un[0], pole[1] - pu * un[1], pole[2] - pu * un[2])
    wn = _norm(wv)
    wv = _mul(wv, 1.0 / max(wn, EPS))
    cos_a = min(max((l1 * l1 + d * d - l2 * l2) / max(2 * l1 * d, EPS), -1.0), 1.0)
    sin_a = math.sqrt(max(0.0, 1.0 - cos_a * cos_a))
    joint = (root[0] + l1 * (cos_a * un[0] + sin_a * wv[0]), root[1] + l1 * (cos_a * un[1] + sin_a * wv[1]),
             root[2] + l1 * (cos_a * un[2] + sin_a * wv[2]))
    end = (root[0] + d * un[0], root[1] + d * un[1], root[2] + d * un[2])
    return joint, end, d, wn


@_jin
def _near(x, bound, band):
    return abs(x - bound) <= band


@_jin
def _keys_hind_v(b, side, key, C, cand, b0, hip, pl, mtp, tgt, sc, L, lat, val):
    """The hind key's candidates (generator._search_beta): val[c] the contact cost (+inf where
    not feasible) or 1.0 / 0.0 (release: feasible or not), NaN where the scalar checks decide."""
    L0, L1, L2 = L[b, 0, 0], L[b, 0, 1], L[b, 0, 2]
    lm = lat[b, 0, side, 1]
    s_m = math.sqrt(max(0.0, 1.0 - lm * lm))
    lim = sc[b, LIM_H]
    rb0, rb1, bs0, bs1 = sc[b, RB0], sc[b, RB1], sc[b, BS0], sc[b, BS1]
    t0, t1 = sc[b, TRI_H0], sc[b, TRI_H1]
    dmin = abs(L0 - L1)
    lo_d = dmin * (1.0 + GUARD_REL)
    lo_b, hi_b = math.radians(1), math.radians(179)
    for c in range(C):
        be = b0 + cand[c]
        ankle = _bone_v(mtp, be, lm, s_m, L2)
        knee, end, d, wn = _ik_v(hip, ankle, L0, L1, pl)
        dist = _norm(_sub(end, hip))
        tk, s0 = _unwrap_v(_turn_v(_sub(knee, hip), _sub(end, knee)), rb0)
        ta, s1 = _unwrap_v(_turn_v(_sub(end, knee), _sub(mtp, end)), rb1)
        g0, g1 = tk * bs0, ta * bs1
        feas = (dist <= lim) and (g0 > BEND_MARGIN) and (g1 > BEND_MARGIN) and (be > lo_b) and (be < hi_b)
        # Past full reach (d > dmax) the scalar IK clamps the ankle and rehangs the foot; dist (d
        # here) is then past the reach limit (< dmax) either way: not feasible, for sure.
        unsure = ((d < lo_d) or (wn <= 1e-6) or _near(dist, lim, GUARD_REL * lim)
                  or _near(g0, BEND_MARGIN, GUARD_ANGLE) or _near(g1, BEND_MARGIN, GUARD_ANGLE)
                  or (s0 < GUARD_ANGLE) or (s1 < GUARD_ANGLE))
        cost = (dist - t0) ** 2 + (_norm(_sub(tgt, end)) - t1) ** 2
        v = (cost if feas else np.inf) if key == 0 else (1.0 if feas else 0.0)
        val[c] = np.nan if unsure else v


@_jin
def _keys_fore_v(b, side, key, C, cand, b0, scap, R_tr, mcp, tgt, sc, L, lat, pole, offs, val):
    """:func:`_keys_hind_v` for a forelimb key (the arc's convexity and the carpus lock too)."""
    L1, L2, L3 = L[b, 1, 1], L[b, 1, 2], L[b, 1, 3]
    lm = lat[b, 1, side, 1]
    s_m = math.sqrt(max(0.0, 1.0 - lm * lm))
    sv = (offs[b, 2, side, 0], offs[b, 2, side, 1], offs[b, 2, side, 2])
    pb = (pole[b, 1, side, 0], pole[b, 1, side, 1], pole[b, 1, side, 2])
    rest_cs = (sc[b, SR_COS], sc[b, SR_SIN])
    swing_rest, k_swing = sc[b, SWING_REST], sc[b, SCAP_SWING]
    lim = sc[b, LIM_F]
    rb2, rb3, bs2, bs3 = sc[b, RB2], sc[b, RB3], sc[b, BS2], sc[b, BS3]
    rw = sc[b, REST_WRIST]
    t0, t1 = sc[b, TRI_F0], sc[b, TRI_F1]
    dmin = abs(L1 - L2)
    lo_d = dmin * (1.0 + GUARD_REL)
    lo_b, hi_b = math.radians(1), math.radians(179)
    tol = math.radians(2.0)
    fv = _sub(tgt, mcp)
    for c in range(C):
        be = b0 + cand[c]
        wrist = _bone_v(mcp, be, lm, s_m, L3)
        v, _, sh = _swing_v(R_tr, scap, wrist, k_swing, swing_rest, sv)
        el, wr, d, wn = _ik_v(sh, wrist, L1, L2, _arm_pole(R_tr, v, pb, rest_cs))
        dist = _norm(_sub(wr, sh))
        ts, s0 = _unwrap_v(_turn_v(_sub(sh, scap), _sub(el, sh)), rb2)
        e = _sub(wr, el)
        te, s1 = _unwrap_v(_turn_v(_sub(el, sh), e), rb3)
        m = _sub(mcp, wr)
        close = _sub(el, tgt)
        c0, c1, c2, c3 = _turn_v(e, m), _turn_v(m, fv), _turn_v(fv, close), _turn_v(close, e)
        convex = ((c0 >= -tol and c1 >= -tol and c2 >= -tol and c3 >= -tol)
                  or (c0 <= tol and c1 <= tol and c2 <= tol and c3 <= tol))
        wt, s2 = _unwrap_v(c0, rw)
        g0, g1 = ts * bs2, te * bs3
        feas = ((dist <= lim) and (g0 > BEND_MARGIN) and (g1 > BEND_MARGIN) and convex and (wt <= rw + WRIST_LOCK)
                and (be > lo_b) and (be < hi_b))
        near_tol = (_near(c0, tol, GUARD_ANGLE) or _near(c0, -tol, GUARD_ANGLE) or _near(c1, tol, GUARD_ANGLE)
                    or _near(c1, -tol, GUARD_ANGLE) or _near(c2, tol, GUARD_ANGLE) or _near(c2, -tol, GUARD_ANGLE)
                    or _near(c3, tol, GUARD_ANGLE) or _near(c3, -tol, GUARD_ANGLE))
        unsure = ((d < lo_d) or (wn <= 1e-6) or _near(dist, lim, GUARD_REL * lim)  # d > dmax: as the hind's
                  or _near(g0, BEND_MARGIN, GUARD_ANGLE) or _near(g1, BEND_MARGIN, GUARD_ANGLE) or near_tol
                  or _near(wt, rw + WRIST_LOCK, GUARD_ANGLE) or (s0 < GUARD_ANGLE) or (s1 < GUARD_ANGLE)
                  or (s2 < GUARD_ANGLE))
        cost = (_norm(_sub(wr, scap)) - t0) ** 2 + (_norm(_sub(tgt, wr)) - t1) ** 2
        v = (cost if feas else np.inf) if key == 0 else (1.0 if feas else 0.0)
        val[c] = np.nan if unsure else v


def _vsearch_beta(limb, sel, wk, alpha, beta0, cand, order, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx, scc, out):
    """:func:`_search_beta` (same arguments, the same keys), each key's candidates in one SIMD
    loop (:func:`_keys_hind_v`, :func:`_keys_fore_v`)."""
    for i in prange(sel.shape[0]):
        _vsearch_beta_animal(sel[i], limb, wk, alpha, beta0, cand, order, rest, L, lat, pole, offs, sc, bx, bc, nx, nc,
                             sx, scc, out)


@_jit
def _vsearch_beta_animal(b, limb, wk, alpha, beta0, cand, order, rest, L, lat, pole, offs, sc, bx, bc, nx, nc, sx,
                         scc, out):
    """Animal b's keys of :func:`_vsearch_beta`."""
    rest, L, lat, pole, offs, sc = (_borrowed(rest), _borrowed(L), _borrowed(lat), _borrowed(pole), _borrowed(offs),
                                    _borrowed(sc))
    bx, bc, nx, nc, sx, scc = _borrowed(bx), _borrowed(bc), _borrowed(nx), _borrowed(nc), _borrowed(sx), _borrowed(scc)
    C = cand.shape[0]
    val = np.empty(C)
    cost = np.empty(C)
    sides = 1 if _half_cycle(b, sc) else 2
    for side in range(sides):
        for key in range(2):
            sac, spine, R_tr, R_pe, so, tgt = _key_pose(b, limb, side, wk[b, key], rest, sc, bx, bc, nx, nc, sx, scc,
                                                        offs)
            al = alpha[b, key]
            b0 = beta0[b, key]
            top, base = _contact_base(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, L, lat, offs)
            if limb == 0:
                _keys_hind_v(b, side, key, C, cand, b0, top, _mv(R_pe, _v3(pole, b, 0, side)), base, tgt, sc, L, lat,
                             val)
            else:
                _keys_fore_v(b, side, key, C, cand, b0, top, R_tr, base, tgt, sc, L, lat, pole, offs, val)
            for c in range(C):  # the candidates near a bound: the scalar checks
                if not val[c] == val[c]:
                    be = b0 + cand[c]
                    ok = _feasible(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, be, sc, L, lat, pole, offs)
                    if key == 1:
                        val[c] = 1.0 if ok else 0.0
                    else:
                        val[c] = (_contact_cost(b, limb, side, top, base, R_tr, tgt, be, sc, L, lat, offs) if ok
                                  else np.inf)
            chosen = b0
            if key == 1:
                for c in order:
                    if val[c] > 0.0:
                        chosen = b0 + cand[c]
                        break
            else:
                best, second, cb = np.inf, np.inf, -1
                for c in range(C):
                    if val[c] < best:
                        best, second, cb = val[c], best, c
                    elif val[c] < second:
                        second = val[c]
                if cb >= 0 and not (second - best <= 1e-9 * best):
                    chosen = b0 + cand[cb]
                elif cb >= 0:  # two costs too close to tell apart here: the scalar search's order
                    chosen = _contact_key(b, limb, side, sac, R_pe, spine, R_tr, so, tgt, al, b0, top, base, cand,
                                          cost, sc, L, lat, pole, offs)
            out[b, side, key] = chosen
    if sides == 1:
        out[b, 1, 0], out[b, 1, 1] = out[b, 0, 0], out[b, 0, 1]


# Each kernel twice: serial for one animal (no thread start-up), parallel over animals for
# batches (numba's prange; ``parallel_over`` animals or more).
evaluate = _jit(_evaluate)
probe = _jit(_probe)
search_beta = _jit(_search_beta)
vprobe = _jit(_vprobe)
vsearch_beta = _jit(_vsearch_beta)
_par = njit(cache=True, fastmath=False, error_model="numpy", parallel=True)


def _twin(f):
    """A copy of f under another name: numba's on-disk cache keys a function by its name and
    line, not by its compile flags, so the parallel build of f needs a name of its own (with
    the same name the serial and parallel kernels would load each other's cached code)."""
    name = f.__name__ + "_parallel"
    g = types.FunctionType(f.__code__.replace(co_name=name, co_qualname=name), f.__globals__, name,
                           f.__defaults__, f.__closure__)
    g.__doc__ = f.__doc__
    return g


evaluate_parallel = _par(_twin(_evaluate))
probe_parallel = _par(_twin(_probe))
search_beta_parallel = _par(_twin(_search_beta))
vprobe_parallel = _par(_twin(_vprobe))
vsearch_beta_parallel = _par(_twin(_vsearch_beta))
#: Batches at least this large (animals x frames for evaluate) use the parallel kernels.
PARALLEL_WORK = 2000


@_jit
def pchip_coefficients(x, y):
    """interp.PeriodicPchip's cubic coefficients for rows of knots x (N, K), values y (N, K):
    returns (N, K, 4) (c0 + c1 s + c2 s^2 + c3 s^3 on each interval)."""
    N, K = x.shape
    out = np.empty((N, K, 4))
    h = np.empty(K)
    delta = np.empty(K)
    m = np.empty(K)
    for n in range(N):
        for k in range(K):
            h[k] = (x[n, k + 1] if k < K - 1 else x[n, 0] + 1.0) - x[n, k]
            delta[k] = (y[n, (k + 1) % K] - y[n, k]) / h[k]
        for k in range(K):
            hk, hp = h[k], h[k - 1]
            dp, dk = delta[k - 1], delta[k]
            if dp * dk > 0:
                w1, w2 = 2 * hk + hp, hk + 2 * hp
                m[k] = (w1 + w2) / (w1 / dp + w2 / dk)
            else:
                m[k] = 0.0
        for k in range(K):
            y0, y1 = y[n, k], y[n, (k + 1) % K]
            m0, m1 = m[k] * h[k], m[(k + 1) % K] * h[k]
            out[n, k, 0] = y0
            out[n, k, 1] = m0
            out[n, k, 2] = 3 * (y1 - y0) - 2 * m0 - m1
            out[n, k, 3] = 2 * (y0 - y1) + m0 + m1
    return out
