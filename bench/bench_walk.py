"""Walk-generation benchmark: prints figures, asserts nothing.

    .venv/bin/python bench/bench_walk.py [--batch 1000] [--repeat 20]

1. one animal (horse), one 60 fps cycle, from skeleton to Motion (keys, heuristics, IK,
   rotations, quaternions), with the compiled kernels and with the numpy reference;
2. a batch of random plausible animals in one generator (animal-cycles per second), split into
   building the keys and evaluating the poses, at the median cycle's 60 fps frame count and at
   the odd and even counts next to it (an even count evaluates half the frames of a
   mirror-symmetric walk and mirrors them); the first batch of a process also pays for the
   first touch of its output memory (large on a VM), so the figure is the median of repeats;
   the walk parameters (walk_params per animal) are computed before and timed apart;
3. pose evaluations per second of a built generator (frames per second of output);
4. our analytic leg IK against ikpy (numerical) on the same 2-bone targets: speed ratio and
   position error.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import zoomorph as zm
from zoomorph.gait import walk_batch, walk_params
from zoomorph.gait.api import walk_params_batch
from zoomorph.gait.generator import WalkGenerator
from zoomorph.gait.ik import two_bone_ik


def _time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def bench_one(repeat):
    horse = zm.animal("horse")
    m = zm.walk(horse, fps=60)
    for _ in range(10):  # warm-up (JIT cache load, allocator)
        zm.walk(horse, fps=60)
    med, best = _time(lambda: zm.walk(horse, fps=60), repeat)
    print(f"one cycle, horse, {m.n_frames} frames at 60 fps ({m.generator.kernel} kernels): median "
          f"{med * 1e3:.2f} ms, best {best * 1e3:.2f} ms (target <= 2 ms)")
    p = walk_params(horse)[0]
    t = np.arange(m.n_frames) * (p.period / m.n_frames)
    med_np, _ = _time(lambda: WalkGenerator([horse], [p], kernel="numpy").evaluate(t), max(3, repeat // 10))
    print(f"    keys + 70 poses with the numpy reference generator: median {med_np * 1e3:.2f} ms")


def bench_batch(n, repeat=3):
    space = zm.morphology_space()
    sks = [space.sample(i) for i in range(n)]
    t0 = time.perf_counter()
    ps = [walk_params(s)[0] for s in sks]
    t_params = time.perf_counter() - t0

    def run(frames=None):
        builds, evals, totals = [], [], []
        for _ in range(repeat):
            t0 = time.perf_counter()
            gen = WalkGenerator(sks, ps)
            t1 = time.perf_counter()
            periods = 1.0 / gen.p["cadence"]
            F = frames or max(2, int(round(60 * float(np.median(periods)))))
            gen.evaluate(periods[:, None] * (np.arange(F)[None, :] / F))
            t2 = time.perf_counter()
            builds.append(t1 - t0)
            evals.append(t2 - t1)
            totals.append(t2 - t0)
        return gen, F, statistics.median(builds), statistics.median(evals), totals

    gen, F, build, ev, totals = run()
    dt = statistics.median(totals)
    lowered = int((gen.lowered.sum(1) > 0).sum())
    print(f"batch of {n} random animals, {F} frames each ({gen.kernel} kernels): {dt:.3f} s, "
          f"{n / dt:,.0f} animal-cycles/s (target >= 10,000); build {build * 1e3:.0f} ms "
          f"({lowered} animals carried lower), evaluate {ev * 1e3:.0f} ms; "
          f"first run {totals[0]:.3f} s")
    # An even number of frames per cycle: the kernels compute the first half of a
    # mirror-symmetric walk and mirror it (generator.MIRROR_EVALUATE); an odd one cannot.
    for F2 in (F + 1, F + 2) if F % 2 else (F - 1, F + 1):
        _, _, b2, e2, tot2 = run(F2)
        how = "even: half computed, half mirrored" if F2 % 2 == 0 else "odd: every frame computed"
        print(f"    the same batch at {F2} frames per cycle ({how}): {n / statistics.median(tot2):,.0f} "
              f"animal-cycles/s, build {b2 * 1e3:.0f} ms, evaluate {e2 * 1e3:.0f} ms")
    print(f"    before that, walk_params (reference choice, transfer, speed) for the {n} animals: "
          f"{t_params * 1e3:.0f} ms ({n / t_params:,.0f} animals/s, one Python call each)")
    t0 = time.perf_counter()
    walk_params_batch(sks)
    t_pb = time.perf_counter() - t0
    print(f"    walk_params_batch (the same parameters, vectorised over the animals; used by walk_batch): "
          f"{t_pb * 1e3:.0f} ms ({n / t_pb:,.0f} animals/s)")
    t0 = time.perf_counter()
    walk_batch(sks, fps=60)
    dt = time.perf_counter() - t0
    print(f"    walk_batch end to end (checks, walk_params_batch, generator, poses): {dt:.3f} s, "
          f"{n / dt:,.0f} animal-cycles/s")
    # Batch after batch into the same arrays (out=): no allocation or first touch of ~2 kB
    # per animal and frame each time.
    prev = walk_batch(sks, fps=60)
    t_fresh, t_reuse, ev_fresh, ev_reuse = [], [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        walk_batch(sks, fps=60)
        t_fresh.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        prev = walk_batch(sks, fps=60, out=prev)  # the earlier batch is spent: keep the new one
        t_reuse.append(time.perf_counter() - t0)
        gen_t = prev.generator
        tt = prev.result.times
        t0 = time.perf_counter()
        gen_t.evaluate(tt)
        ev_fresh.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        gen_t.evaluate(tt, out=prev.result)
        ev_reuse.append(time.perf_counter() - t0)
    m_f, m_r = statistics.median(t_fresh), statistics.median(t_reuse)
    print(f"    walk_batch into an earlier batch's arrays (out=): {m_r:.3f} s, {n / m_r:,.0f} animal-cycles/s "
          f"(fresh arrays in the same runs: {m_f:.3f} s, {n / m_f:,.0f}/s); evaluate alone "
          f"{statistics.median(ev_reuse) * 1e3:.0f} ms into reused arrays, {statistics.median(ev_fresh) * 1e3:.0f} ms "
          f"into fresh ones")



def bench_eval(repeat):
    horse = zm.animal("horse")
    p = walk_params(horse)[0]
    gen = WalkGenerator([horse], [p])
    t = np.random.default_rng(0).uniform(0, 10, 6000)
    med, _ = _time(lambda: gen.evaluate(t), max(3, repeat // 4))
    print(f"pose evaluations: {t.size / med:,.0f} poses/s (6000 random times in one call, {med * 1e3:.1f} ms)")


def bench_ik(n_ours=100_000, n_ikpy=200):
    try:
        from ikpy.chain import Chain
        from ikpy.link import OriginLink, URDFLink
    except ImportError:
        print("ikpy not installed (pip install ikpy): IK comparison skipped")
        return
    rng = np.random.default_rng(1)
    l1, l2 = 0.45, 0.50  # a horse-like femur and tibia (m)
    # Reachable targets in the sagittal (y, z) plane below the hip at the origin.
    r = rng.uniform(0.3, 0.9, n_ours) * (l1 + l2)
    a = rng.uniform(np.radians(-40), np.radians(40), n_ours)
    tgt = np.stack([np.zeros(n_ours), r * np.sin(a), -r * np.cos(a)], -1)
    root = np.zeros_like(tgt)
    pole = np.broadcast_to([0.0, 1.0, 0.0], tgt.shape)
    t0 = time.perf_counter()
    res = two_bone_ik(root, tgt, l1, l2, pole)
    ours = (time.perf_counter() - t0) / n_ours
    # End point from our joint: verify by forward kinematics of the chain we returned.
    d2 = res.joint + l2 * (tgt - res.joint) / np.linalg.norm(tgt - res.joint, axis=-1, keepdims=True)
    err_ours = np.linalg.norm(d2 - tgt, axis=-1).max()
    bone_err = max(np.abs(np.linalg.norm(res.joint, axis=-1) - l1).max(),
                   np.abs(np.linalg.norm(tgt - res.joint, axis=-1) - l2).max())
    chain = Chain(name="leg", links=[
        OriginLink(),
        URDFLink(name="hip", origin_translation=[0, 0, 0], origin_orientation=[0, 0, 0], rotation=[1, 0, 0]),
        URDFLink(name="knee", origin_translation=[0, 0, -l1], origin_orientation=[0, 0, 0], rotation=[1, 0, 0]),
        URDFLink(name="foot", origin_translation=[0, 0, -l2], origin_orientation=[0, 0, 0], rotation=[0, 0, 0]),
    ], active_links_mask=[False, True, True, False])
    errs = []
    t0 = time.perf_counter()
    for k in range(n_ikpy):
        q = chain.inverse_kinematics(tgt[k], initial_position=[0, 0.3, -0.6, 0])
        errs.append(np.linalg.norm(chain.forward_kinematics(q)[:3, 3] - tgt[k]))
    theirs = (time.perf_counter() - t0) / n_ikpy
    print(f"leg IK: ours {ours * 1e9:.0f} ns/target (vectorised, {n_ours} targets), max error {err_ours:.1e} m, "
          f"bone-length error {bone_err:.1e} m; ikpy {theirs * 1e6:.0f} us/target, max error {max(errs):.1e} m "
          f"-> ours {theirs / ours:,.0f}x faster (target >= 100x at <= 1e-9 m)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=20)
    a = ap.parse_args()
    bench_one(a.repeat)
    bench_batch(a.batch, max(3, a.repeat // 5))
    bench_eval(a.repeat)
    bench_ik()


if __name__ == "__main__":
    main()
