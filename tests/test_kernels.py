"""The compiled walk kernels (numba) against the numpy generator, their specification.

Every field of the walk must agree to 1e-9 (positions in metres, quaternions), and every
discrete decision (contacts, reachability, planted pivot, how far the body is lowered) must be
the same, for every library animal and for random plausible animals at random speeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import zoomorph as zm
from zoomorph.errors import ZoomorphError
from zoomorph.gait import generator as G
from zoomorph.gait.api import walk_params
from zoomorph.gait.generator import WalkGenerator
from zoomorph.gait.interp import PeriodicPchip
from zoomorph.skeleton.library import animal_names
from zoomorph.skeleton.topology import JOINT

kernels = pytest.importorskip("zoomorph.gait._kernels", reason="numba not installed")

FIELDS = ("positions", "q_world", "q_local", "t_local", "targets")
EXACT = ("contacts", "reachable", "pivot")


def _pair(sks, ps, fps=60.0, travel=True):
    gk = WalkGenerator(sks, ps, travel=travel, kernel="numba")
    gn = WalkGenerator(sks, ps, travel=travel, kernel="numpy")
    periods = 1.0 / gn.p["cadence"]
    F = max(2, int(round(fps * float(np.median(periods)))))
    t = periods[:, None] * (np.arange(F)[None, :] / F)
    return gk, gn, gk.evaluate(t), gn.evaluate(t)


def _assert_same(gk, gn, rk, rn):
    assert gk.kernel == "numba" and gn.kernel == "numpy"
    np.testing.assert_allclose(gk.lowered, gn.lowered, atol=1e-12)
    np.testing.assert_allclose(gk.head_raised, gn.head_raised, atol=1e-12)
    for f in FIELDS:
        a, b = getattr(rk, f), getattr(rn, f)
        assert a.shape == b.shape, f
        assert np.all(np.isfinite(a)), f
        assert np.abs(a - b).max() <= 1e-9, (f, np.abs(a - b).max())
    for f in EXACT:
        np.testing.assert_array_equal(getattr(rk, f), getattr(rn, f), err_msg=f)
    for limb in ("hind", "fore"):
        for k in ("alpha", "beta"):
            np.testing.assert_allclose(gk.foot[limb][k], gn.foot[limb][k], atol=1e-12, err_msg=f"{limb} {k}")


@pytest.mark.parametrize("name", animal_names())
def test_kernels_match_numpy_for_every_library_animal(name):
    sk = zm.animal(name)
    p = walk_params(sk)[0]
    _assert_same(*_pair([sk], [p]))


def test_kernels_match_numpy_for_a_batch_in_place():
    """A batch large enough for the parallel kernels, with the walk in place."""
    space = zm.morphology_space()
    sks = [space.sample(1000 + i) for i in range(40)]
    ps = [walk_params(s)[0] for s in sks]
    gk, gn, rk, rn = _pair(sks, ps, travel=False)
    assert 40 * rk.positions.shape[1] >= kernels.PARALLEL_WORK
    _assert_same(gk, gn, rk, rn)
    assert np.abs(rk.positions[..., 1]).max() < 10 * max(s.hip_height for s in sks)  # not travelling


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), froude=st.floats(0.05, 0.4), temperature=st.floats(0.5, 1.3))
def test_kernels_match_numpy_for_random_animals_and_speeds(seed, froude, temperature):
    sk = zm.morphology_space().sample(seed, temperature=temperature)
    try:
        p = walk_params(sk, froude=froude)[0]
    except ZoomorphError as e:  # e.g. so fast that this animal would trot: refused, not a walk
        assume("trot" not in str(e))
        raise
    _assert_same(*_pair([sk], [p], fps=30.0))


def test_pchip_coefficients_match_numpy():
    rng = np.random.default_rng(3)
    x = np.sort(rng.uniform(0, 1, (7, 5)), -1)
    y = rng.normal(size=(7, 5, 3))
    a = PeriodicPchip(x, y)
    b = PeriodicPchip(x, y, kernels=kernels)
    np.testing.assert_allclose(b.coef, a.coef, atol=1e-12)
    u = rng.uniform(-1, 2, (7, 50))
    np.testing.assert_allclose(b(u), a(u), atol=1e-12)


def test_kernel_constants_are_the_generators():
    for name in ("REACH", "BEND_MARGIN", "WRIST_LOCK", "CARPUS_LOCK_ROUNDS", "CARPUS_LOCK_RAMP", "CARPUS_LOCK_SPAN",
                 "LOCK_ITERATIONS", "LOCK_TURN_RATIO", "SHOULDER_GUARD", "GUARD_ITERATIONS", "FLAT_AT", "HEEL_OFF_AT",
                 "PRE_LAND", "EDGE_PHASES"):
        assert getattr(kernels, name) == getattr(G, name), name
    assert kernels.MOVING == G.MOVING_JOINTS
    np.testing.assert_array_equal(kernels.HIND_IDX, G._HIND_IDX)
    np.testing.assert_array_equal(kernels.FORE_IDX, G._FORE_IDX)


def test_kernel_choice_is_explicit(monkeypatch):
    sk = zm.animal("cat")
    p = walk_params(sk)[0]
    with pytest.raises(ValueError, match="kernel must be one of"):
        WalkGenerator([sk], [p], kernel="fortran")
    monkeypatch.setenv("ZOOMORPH_KERNEL", "numpy")
    assert WalkGenerator([sk], [p]).kernel == "numpy"
    with pytest.raises(ValueError, match="needs numba"):
        WalkGenerator([sk], [p], kernel="numba")
    monkeypatch.delenv("ZOOMORPH_KERNEL")
    assert WalkGenerator([sk], [p]).kernel == "numba"
    assert zm.walk(sk).generator.kernel == "numba"


@pytest.mark.parametrize("name, before_mm", [("rhino", 36.3), ("brown_bear", 35.1), ("african_elephant", 14.4)])
def test_lowering_takes_only_what_the_legs_need(name, before_mm):
    """Regression: the 2.5 deg beta grid put the contact key a few mm past the probe's reach
    limit whatever the pelvis height, so the lowering loop ran all its rounds and carried these
    animals 14-36 mm lower than their reference walks. Now the keys respect the limit and the
    loop stops when the deficit no longer shrinks."""
    sk = zm.animal(name)
    gen = WalkGenerator([sk], [walk_params(sk)[0]])
    assert gen.lowered.max() * 1000 < min(10.0, before_mm / 3)


def test_random_animals_are_not_lowered_far_past_their_first_deficit():
    space = zm.morphology_space()
    sks = [space.sample(i) for i in range(60)]
    ps = [walk_params(s)[0] for s in sks]
    gen = WalkGenerator(sks, ps)
    # The first probe's deficits: the walk keyed with the unlowered parameters.
    g0 = WalkGenerator(sks, ps)
    g0.p = G.stack_params(ps)
    g0._pack_static()
    g0._keys()
    dh, df, _, _ = g0._reach_deficit(np.arange(len(sks)))
    bound = 3.0 * np.stack([dh, df], -1) + 2e-3 * np.array([[s.hip_height for s in sks]]).T
    assert np.all(gen.lowered <= bound + 1e-9), np.max(gen.lowered - bound)
    assert math.isfinite(float(gen.lowered.sum()))


def test_parallel_kernels_are_parallel_builds_of_their_own():
    """numba's disk cache keys a function by name and line, not by its flags: the parallel
    kernels must carry names of their own, or each process loads whichever build was cached
    first (the batch ran on one thread)."""
    for name in ("evaluate", "probe", "vprobe", "search_beta", "vsearch_beta"):
        serial, par = getattr(kernels, name), getattr(kernels, name + "_parallel")
        assert par.targetoptions.get("parallel") and not serial.targetoptions.get("parallel")
        assert par.py_func.__qualname__ != serial.py_func.__qualname__
        assert par.py_func.__code__.co_code == serial.py_func.__code__.co_code  # same kernel


def test_borrowed_array_is_the_same_data_without_ownership():
    """_borrowed gives a view of the same memory (reads and writes go through) whose meminfo is
    empty, so handing it to helpers costs no reference counting; the owner keeps it alive."""
    from numba import njit

    @njit
    def fill_through_borrowed(a):
        v = kernels._borrowed(a)
        for i in range(v.shape[0]):
            for j in range(v.shape[1]):
                v[i, j] = v[i, j] * 2.0 + i
        return v.shape[0] * v.shape[1], v[1, 2]

    a = np.arange(12.0).reshape(3, 4)
    n, x = fill_through_borrowed(a)
    assert n == 12 and x == 6.0 * 2 + 1
    np.testing.assert_array_equal(a, np.arange(12.0).reshape(3, 4) * 2.0 + np.arange(3)[:, None])


def _probe_rows(gen, b, n):
    """kernels._probe_at at every phase k / n for animal b: (n, 9) rows (needs, low, flags)."""
    a = gen.pk
    args = [a[k] for k in ("rest", "L", "lat", "pole", "offs", "sc", "bx", "bc", "nx", "nc", "sx", "scc", "fx", "fc", "fk")]
    return np.array([kernels._probe_at(b, k / n, *args) for k in range(n)])


@pytest.mark.parametrize("name", ["horse", "brown_bear", "cat", "african_elephant"])
def test_right_legs_repeat_the_left_ones_half_a_cycle_later(name):
    """What lets the probe look at half the cycle (generator.MIRROR_PROBE): in a walk whose
    right feet touch down half a cycle after the left ones, every right-leg value of the probe
    at phase u is the left leg's at u - 1/2, and the skull's low point the same, to rounding."""
    sk = zm.animal(name)
    gen = WalkGenerator([sk], [walk_params(sk)[0]], kernel="numba")
    n = 96
    a = gen.pk
    assert kernels._mirrored(0, n, a["sc"], a["fx"], a["fc"], a["fk"])
    r = _probe_rows(gen, 0, n)
    back = np.roll(np.arange(n), n // 2)  # row k - n/2 for row k
    np.testing.assert_allclose(r[:, 1], r[back, 0], atol=1e-12)  # hind needs
    np.testing.assert_allclose(r[:, 3], r[back, 2], atol=1e-12)  # fore needs
    np.testing.assert_allclose(r[:, 4], r[back, 4], atol=1e-12)  # skull low point
    np.testing.assert_array_equal(r[:, 6], r[back, 5])  # out of reach flags
    np.testing.assert_array_equal(r[:, 8], r[back, 7])
    assert not kernels._mirrored(0, n - 1, a["sc"], a["fx"], a["fc"], a["fk"])  # u - 1/2 no probe phase


def test_an_asymmetric_walk_is_probed_on_both_sides():
    """Right feet not half a cycle after the left ones: both sides are probed, and the walk is
    the numpy generator's (which always probes both)."""
    sk = zm.animal("dog")
    p = walk_params(sk)[0].replace(phase_hind_r=0.45, phase_fore_r=0.8)
    gk, gn, rk, rn = _pair([sk], [p])
    a = gk.pk
    assert not kernels._mirrored(0, 96, a["sc"], a["fx"], a["fc"], a["fk"])
    _assert_same(gk, gn, rk, rn)


def _ulps(a, b):
    """|a - b| in units in the last place of b (at least the smallest normal's)."""
    return np.abs(a - b) / np.spacing(np.maximum(np.abs(b), np.finfo(float).tiny))


def test_polynomial_sine_and_cosine_are_libms_to_a_few_ulp():
    """The vectorised probe's sin and cos (one reduction by pi/2 in three parts, Taylor series)
    against libm: across the angles a walk meets, the multiples of pi/4 where the quadrant
    changes, tiny angles and signed zeros."""
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-20, 20, 200_000), rng.uniform(-1e-3, 1e-3, 10_000),
                        np.arange(-64, 65) * (math.pi / 4), np.nextafter(np.arange(-64, 65) * (math.pi / 4), 0),
                        [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e4, -1e4]])
    s, c = np.empty_like(x), np.empty_like(x)
    kernels.sincos(x, s, c)
    assert _ulps(s, np.sin(x)).max() <= 4 and _ulps(c, np.cos(x)).max() <= 4
    assert np.signbit(s[x == 0]).tolist() == np.signbit(x[x == 0]).tolist()  # sin(-0) = -0


def test_polynomial_atan2_is_libms_to_a_few_ulp_with_its_signed_zeros():
    rng = np.random.default_rng(4)
    n = 200_000
    mag = 10.0 ** rng.uniform(-6, 3, (2, n))
    y, x = mag * rng.choice([-1.0, 1.0], (2, n))
    t = np.tan(np.array([math.pi / 8, 3 * math.pi / 8]))  # where the reduction switches
    y = np.concatenate([y, t, -t, np.ones(4), [1.0, -1.0, 0.0, -0.0, 0.0, -0.0, 0.0, -0.0, 2.0, -2.0]])
    x = np.concatenate([x, np.ones(4), [1.0, -1.0, 1.0, -1.0], [0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 0.0, -0.0, -0.0, 0.0]])
    out = np.empty_like(x)
    kernels.atan2(y, x, out)
    ref = np.arctan2(y, x)
    assert _ulps(out, ref).max() <= 4
    assert np.signbit(out).tolist() == np.signbit(ref).tolist()
    zeros = (y == 0) & (x == 0)
    np.testing.assert_array_equal(out[zeros], ref[zeros])  # +-0 or +-pi as libm


@pytest.mark.parametrize("mirror", [True, False])
def test_the_vectorised_probe_is_the_scalar_one(mirror):
    """kernels.vprobe (phases as arrays, SIMD loops, the scalar chain where a leg nears its
    reach or a hock its bend margin) against kernels.probe, phase by phase: the same girdle
    drops and skull low points to 1e-12 m and the same out-of-reach flags. Keyed without
    fitting (fit=False), many legs do not reach, so the scalar chains are exercised too."""
    space = zm.morphology_space()
    sks = [zm.animal(n) for n in animal_names()] + [space.sample(900 + i, temperature=1.4) for i in range(120)]
    ps = [walk_params(s)[0] for s in sks]
    for fit in (False, True):
        gen = WalkGenerator(sks, ps, kernel="numba", fit=fit)
        a = gen.pk
        args = [a[k] for k in ("rest", "L", "lat", "pole", "offs", "sc", "bx", "bc", "nx", "nc", "sx", "scc", "fx",
                               "fc", "fk")]
        sel = np.arange(len(sks))
        out = {}
        for name in ("probe", "vprobe"):
            need, low = np.empty((len(sks), 4)), np.empty(len(sks))
            getattr(kernels, name)(sel, 96, mirror, *args, need, low)
            out[name] = need, low
        (n0, l0), (n1, l1) = out["probe"], out["vprobe"]
        np.testing.assert_allclose(n1[:, :2], n0[:, :2], atol=1e-12, rtol=0)
        np.testing.assert_array_equal(n1[:, 2:], n0[:, 2:])
        np.testing.assert_allclose(l1, l0, atol=1e-12, rtol=0)
        if not fit:
            assert (n0[:, :2] > 0).sum() > 40  # legs out of reach: repairs on the scalar chains
            assert n0[:, 2:].sum() > 0  # and some not even then


def _built_with_and_without(monkeypatch, switch, first_seed, n=60):
    """Generators of the same n random animals with the generator's module flag ``switch`` on
    (True) and off (False)."""
    space = zm.morphology_space()
    sks = [space.sample(first_seed + i, temperature=1.5) for i in range(n)]
    ps = [walk_params(s)[0] for s in sks]
    gens = {}
    for on in (True, False):
        monkeypatch.setattr(G, switch, on)
        gens[on] = WalkGenerator(sks, ps, kernel="numba")
    return gens


def test_the_vectorised_probe_lowers_as_the_scalar_one(monkeypatch):
    """The whole fit with either probe: the same animals carried lower by the same amounts."""
    gens = _built_with_and_without(monkeypatch, "VECTOR_PROBE", 700)
    res = {on: (g.lowered, g.head_raised) for on, g in gens.items()}
    assert (res[True][0] > 0).sum() > 5
    np.testing.assert_allclose(res[True][0], res[False][0], atol=1e-12)
    np.testing.assert_allclose(res[True][1], res[False][1], atol=1e-12)


@pytest.mark.parametrize("fit", [False, True])
def test_the_vectorised_beta_search_chooses_the_scalar_searchs_keys(fit):
    """kernels.vsearch_beta (every candidate of a key in one SIMD loop, the scalar checks near a
    bound) against kernels.search_beta: the same beta at every key of both limbs and sides,
    to the bit (the keys are candidates: a different choice would be 2.5 deg off)."""
    space = zm.morphology_space()
    sks = [zm.animal(n) for n in animal_names()] + [space.sample(1300 + i, temperature=1.4) for i in range(150)]
    ps = [walk_params(s)[0] for s in sks]
    ps[0] = ps[0].replace(phase_hind_r=0.45, phase_fore_r=0.8)  # an asymmetric walk: both sides searched
    gen = WalkGenerator(sks, ps, kernel="numba", fit=fit)
    a = gen.pk
    B = len(sks)
    sel = np.arange(B)
    rng = np.random.default_rng(5)
    for limb in (0, 1):
        for trial in range(2):
            # the generator's own key phases and angles, and then jittered ones (other chains)
            wk = np.stack([np.full(B, 0.0), gen.p["duty_factor"]], -1)
            if trial:
                wk = wk + rng.uniform(0, 0.05, (B, 2))
            alpha = rng.uniform(0.5, 1.4, (B, 2))
            beta0 = rng.uniform(0.6, 1.6, (B, 2))
            out = {}
            for name in ("search_beta", "vsearch_beta"):
                o = np.zeros((B, 2, 2))
                getattr(kernels, name)(limb, sel, wk, alpha, beta0, G._CANDIDATES, G._BY_OFFSET, a["rest"], a["L"],
                                       a["lat"], a["pole"], a["offs"], a["sc"], a["bx"], a["bc"], a["nx"], a["nc"],
                                       a["sx"], a["scc"], o)
                out[name] = o
            np.testing.assert_array_equal(out["vsearch_beta"], out["search_beta"])
            assert np.any(out["search_beta"] != beta0[:, None, :])  # candidates other than the formula's chosen


def test_the_vectorised_beta_search_builds_the_scalar_ones_walk(monkeypatch):
    gens = _built_with_and_without(monkeypatch, "VECTOR_SEARCH", 1700)
    res = {on: (g.lowered, g._beta) for on, g in gens.items()}
    np.testing.assert_array_equal(res[True][0], res[False][0])
    for limb in ("hind", "fore"):
        np.testing.assert_array_equal(res[True][1][limb], res[False][1][limb])


def test_the_mirrored_probe_lowers_as_the_full_one(monkeypatch):
    """With and without the mirror shortcut the same animals are carried lower by the same
    amounts (to 1e-12 m) and every frame's reachability is the same."""
    space = zm.morphology_space()
    sks = [space.sample(500 + i, temperature=1.5) for i in range(60)]
    ps = [walk_params(s)[0] for s in sks]
    res = {}
    for mirror in (True, False):
        monkeypatch.setattr(G, "MIRROR_PROBE", mirror)
        gen = WalkGenerator(sks, ps, kernel="numba")
        t = (1.0 / gen.p["cadence"])[:, None] * (np.arange(30)[None, :] / 30)
        res[mirror] = gen.lowered, gen.head_raised, gen.evaluate(t)
    (l1, h1, r1), (l0, h0, r0) = res[True], res[False]
    assert (l1 > 0).sum() > 5  # the sample has animals that needed lowering
    np.testing.assert_allclose(l1, l0, atol=1e-12)
    np.testing.assert_allclose(h1, h0, atol=1e-12)
    np.testing.assert_array_equal(r1.reachable, r0.reachable)
    assert np.abs(r1.positions - r0.positions).max() < 1e-9


def _mirror_pair(monkeypatch, sks, ps, t, travel=True):
    """The kernels' poses at t with and without the mirrored half (generator.MIRROR_EVALUATE)."""
    res = {}
    for mirror in (True, False):
        monkeypatch.setattr(G, "MIRROR_EVALUATE", mirror)
        res[mirror] = WalkGenerator(sks, ps, travel=travel, kernel="numba").evaluate(t)
    return res[True], res[False]


def _assert_same_poses(a, b, tol=1e-12):
    for f in ("positions", "q_local", "t_moving", "targets", "q_world"):
        assert np.abs(getattr(a, f) - getattr(b, f)).max() <= tol, (f, np.abs(getattr(a, f) - getattr(b, f)).max())
    for f in EXACT + ("contacts",):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


@pytest.mark.parametrize("travel", [True, False])
@pytest.mark.parametrize("name, frames", [("horse", 70), ("african_elephant", 84), ("brown_bear", 56), ("cat", 48),
                                          ("dog", 2), ("dog", 1000)])
def test_the_mirrored_second_half_of_a_cycle_is_its_full_evaluation(monkeypatch, name, frames, travel):
    """A mirror-symmetric walk sampled with an even number of frames per cycle: the kernel
    computes the first half and mirrors it (left <-> right, x -> -x, quaternions x -y -z w,
    moved on by the travel); every field equals the frame-by-frame evaluation to 1e-12 and
    every contact, pivot and reachability flag is the same (an elephant's frame falls exactly
    on a lift-off, where the mirrored side's phase rounds the other way: its contact is worked
    out at its own phase)."""
    from zoomorph.gait.api import frame_times

    sk = zm.animal(name)
    p = walk_params(sk)[0]
    t, _ = frame_times(p.period, frames / p.period)  # the frames of that many per cycle
    F = len(t)
    assert F == frames
    gen = WalkGenerator([sk], [p], kernel="numba")
    a_ = gen.pk
    tt = np.ascontiguousarray(t[None])
    assert kernels._mirrored(0, F, a_["sc"], a_["fx"], a_["fc"], a_["fk"])
    assert kernels._half_apart(tt, 0, F // 2, gen.p["cadence"][0])  # the shortcut is taken
    a, b = _mirror_pair(monkeypatch, [sk], [p], t, travel)
    _assert_same_poses(a, b)
    knee_z = a.positions[0, :, JOINT["knee_l"], 2]
    assert np.abs(knee_z[F // 2:] - knee_z[:F // 2]).max() > 0.01  # the halves are not the same pose


def test_a_mirrored_batch_is_its_full_evaluation(monkeypatch):
    """Random animals and the two plantigrade library ones at 40 frames each, and
    the same animals at frames that are not half a cycle apart (41 frames, and 40 frames at
    uneven times): the shortcut is taken only where it holds, and the poses are the same."""
    space = zm.morphology_space()
    sks = [space.sample(900 + i, temperature=1.2) for i in range(40)] + [zm.animal("brown_bear"), zm.animal("rat")]
    ps = [walk_params(s)[0] for s in sks]
    periods = np.array([q.period for q in ps])
    rng = np.random.default_rng(3)
    for F, jitter in ((40, 0.0), (41, 0.0), (40, 1e-6)):
        t = periods[:, None] * (np.arange(F)[None, :] / F) + jitter * rng.random((len(sks), F))
        a, b = _mirror_pair(monkeypatch, sks, ps, t)
        _assert_same_poses(a, b, 1e-12 if jitter == 0 else 0.0)
        taken = [kernels._half_apart(np.ascontiguousarray(t), i, F // 2, 1.0 / periods[i]) for i in range(len(sks))]
        assert all(taken) if (F % 2 == 0 and jitter == 0) else not any(taken), (F, jitter)


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_a_symmetric_walk_has_the_same_keys_on_both_sides(kernel):
    """Right feet half a cycle after the left ones: the right side's beta keys are the left's
    (searched once); with other phases each side is searched on its own."""
    sks = [zm.animal(n) for n in ("horse", "cat", "brown_bear")]
    ps = [walk_params(s)[0] for s in sks]
    ps.append(ps[0].replace(phase_hind_r=0.45))
    sks.append(sks[0])
    gen = WalkGenerator(sks, ps, kernel=kernel)
    np.testing.assert_array_equal(G.half_cycle_apart(gen.p), [True, True, True, False])
    for limb in ("hind", "fore"):
        beta = gen.foot[limb]["beta"]  # (B, S, K)
        np.testing.assert_array_equal(beta[:3, 0], beta[:3, 1])


def test_keys_rebuilt_for_the_lowered_animals_alone_are_a_full_rebuilds(monkeypatch):
    """The lowering rounds rebuild the keys of the animals they changed alone
    (WalkGenerator._keys_of): every key, interpolant, packed kernel row, lowering and pose is
    the same, to the bit, as rebuilding every animal's keys each round."""
    space = zm.morphology_space()
    sks = [space.sample(300 + i, temperature=1.3) for i in range(40)]
    ps = [walk_params(s)[0] for s in sks]
    subsets = []
    keys_of = WalkGenerator._keys_of
    monkeypatch.setattr(WalkGenerator, "_keys_of", lambda self, sel: (subsets.append(len(sel)), keys_of(self, sel)))
    part = WalkGenerator(sks, ps, kernel="numba")
    assert subsets and 0 < min(subsets) < len(sks)  # some rounds changed only some animals
    monkeypatch.setattr(WalkGenerator, "_keys_of", lambda self, sel: WalkGenerator._keys(self))
    full = WalkGenerator(sks, ps, kernel="numba")
    for k in full.pk:
        np.testing.assert_array_equal(part.pk[k], full.pk[k], err_msg=k)
    np.testing.assert_array_equal(part.lowered, full.lowered)
    np.testing.assert_array_equal(part.head_raised, full.head_raised)
    for a, b in zip(part.kp + part.kn + part.ks, full.kp + full.kn + full.ks):
        np.testing.assert_array_equal(a, b)
    for name in ("ip_body", "ip_neck", "ip_scap"):
        np.testing.assert_array_equal(getattr(part, name).coef, getattr(full, name).coef, err_msg=name)
    for limb in ("hind", "fore"):
        for k, v in full.foot[limb].items():
            mine = part.foot[limb][k]
            if isinstance(v, PeriodicPchip):
                np.testing.assert_array_equal(mine.coef, v.coef, err_msg=f"{limb} {k}")
                np.testing.assert_array_equal(mine.h, v.h, err_msg=f"{limb} {k}")
            else:
                np.testing.assert_array_equal(mine, v, err_msg=f"{limb} {k}")
    t = (1.0 / full.p["cadence"])[:, None] * (np.arange(24)[None, :] / 24)
    rp, rf = part.evaluate(t), full.evaluate(t)
    for f in FIELDS + EXACT:
        np.testing.assert_array_equal(getattr(rp, f), getattr(rf, f), err_msg=f)


def test_pchip_assign_sets_rows_and_refuses_other_shapes():
    rng = np.random.default_rng(5)
    x = np.sort(rng.uniform(0, 1, (6, 4)), -1)
    y = rng.normal(size=(6, 4))
    a = PeriodicPchip(x.copy(), y.copy(), kernels=kernels)
    b = PeriodicPchip(x[[1, 4]] * 0.9, y[[1, 4]] + 1.0, kernels=kernels)
    a.assign(np.array([1, 4]), b)
    np.testing.assert_array_equal(a.coef[[1, 4]], b.coef)
    u = rng.uniform(0, 1, (2, 9))
    np.testing.assert_array_equal(PeriodicPchip(a.x[[1, 4]], a.y[[1, 4]], kernels=kernels)(u), b(u))
    np.testing.assert_array_equal(a.h[[1, 4]], b.h)
    np.testing.assert_array_equal(a.x[[0, 2, 3, 5]], x[[0, 2, 3, 5]])
    with pytest.raises(ValueError, match="assign"):
        a.assign(np.array([0]), PeriodicPchip(x[:1, :3], y[:1, :3], kernels=kernels))


def test_kernels_match_numpy_where_the_carpus_lock_stops_at_the_digits_line():
    """A random animal (found by a randomized search) whose carpus lock would turn the
    metacarpal past the digit's line: there the metacarpal stops in line with the digit (the
    fetlock straight), in both generators."""
    from zoomorph.gait.generator import sagittal_turn

    sk = zm.morphology_space().sample(1968, temperature=1.3)
    base = walk_params(sk)[0]
    p = walk_params(sk, speed=base.speed * 1.3, duty_factor=0.699494443696071, alpha_lifted=math.radians(-47.3),
                    r1=0.30692430388870995, pelvis_roll=0.0)[0]
    gk, gn, rk, rn = _pair([sk], [p], fps=240.0)
    _assert_same(gk, gn, rk, rn)
    stance = rk.contacts[0, :, 2]  # fore left
    M, W, T = (rk.positions[0][:, JOINT[n]] for n in ("mcp_l", "wrist_l", "fingertip_l"))
    fetlock = sagittal_turn(M - W, T - M)
    assert np.sum(stance & (np.abs(fetlock) < 1e-9)) >= 5  # the limit holds at these frames


@pytest.mark.parametrize("seed, temp, speed_factor, duty, lift, r1, roll", [
    # a forelimb that ends its swing reaching in line with a long scapula: the elbow's pole
    # swings with the arm (3728), the shoulder guard turns the scapula (730)
    (730, 1.01, 1.01, 0.591602568898225, -30.811551153728086, 0.10892177079206414, 0.0),
    (3728, 1.190687274829982, 1.1540362334622674, 0.6952300532200464, -27.81619273928122, 0.25561047129846953,
     3.9957064328964274),
    # a soft reach easing the metatarsus cannot meet (it ends at the nearest, no longer dropped)
    (1844, 1.1995546250420512, 0.9585198923576117, 0.6547355461023793, -43.20908936357132, 0.4147002852416406,
     10.487998696136032),
    # the digit's extra knot early in the swing
    (5646, 1.202106450326346, 0.7055735696773653, 0.5661990116397801, -30.702389296081215, 0.25928111926319863, 0.0),
])
def test_kernels_match_numpy_for_random_animals_found_by_the_search(seed, temp, speed_factor, duty, lift, r1, roll):
    """Random animals a randomized search found defects in (tests/test_walk.py): both
    generators alike; for 730 the shoulder guard engages (its shoulder held at the bound)."""
    from zoomorph.gait.generator import SHOULDER_GUARD, sagittal_turn

    sk = zm.morphology_space().sample(seed, temperature=temp)
    base = walk_params(sk)[0]
    p = walk_params(sk, speed=base.speed * speed_factor, duty_factor=duty, alpha_lifted=math.radians(lift), r1=r1,
                    pelvis_roll=math.radians(roll))[0]
    gk, gn, rk, rn = _pair([sk], [p], fps=240.0)
    _assert_same(gk, gn, rk, rn)
    P = rk.positions[0]
    A, S, E = (P[:, JOINT[n]] for n in ("scapula_end_l", "shoulder_l", "elbow_l"))
    held = np.abs(sagittal_turn(S - A, E - S) + SHOULDER_GUARD) < 1e-9
    assert (held.sum() >= 3) == (seed == 730), held.sum()
