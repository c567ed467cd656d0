"""Triple-octahedron VGT (Xu et al. 2001): wall time of

  - all inverse-kinematics solutions of one pose, all in runtime C (method "c": Ehrlich-Aberth on det (18)
    through Res(q, p), recovery in one C call; cold from the seed roots, and warm-started along a smooth
    trajectory), and (method "fast", the previous default: generated C for k_ij
    and the elimination coefficients, the 128x128 eigenproblem, back-substitution and Newton in
    runtime/c/vgt_offload.c), on the paper's pose (median of >= 20 runs, with the per-stage breakdown) and
    on 20 seeded random poses (one run each); baselines timed in the same run: the NumPy path
    (method "reference", same offsets), the path before the C kernels (method "reference" with
    vgt.PREVIOUS_OFFSETS), both also cross-checking the real solutions, and one LAPACK eigenvalue
    solve of a 128x128 matrix, the irreducible core of the method;
  - one branch-tracking step in C (runtime/c/vgt_offload.c, a controller's per-cycle call), timed over a
    trajectory of 20,000 poses in one C call; baseline: one evaluation of the generated
    constraint_residual (residual + Jacobian), timed as a batch.

Usage: bench_vgt.py [--quick] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
from collections import Counter
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg as sla

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import runtime  # noqa: E402
from runtime.vgt import solver as vgt  # noqa: E402

MODEL = "xu2001_triple_octahedron"
STAGES = ("elimination", "roots", "recovery", "real_polish")


def random_pose(rng):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.3).as_matrix()
    T[:3, 3] = [rng.normal() * 5, rng.normal() * 5, 55 + rng.normal() * 4]
    return T


def within(a, b, tol=1e-8):
    """Every real solution of result a is one of result b (angles compared through exp(i angle))."""
    A = np.exp(1j * np.array([s.angles for s in a.real]).reshape(-1, 6))
    B = np.exp(1j * np.array([s.angles for s in b.real]).reshape(-1, 6))
    return all(B.size and np.abs(B - x).max(axis=1).min() < tol for x in A)


def same_real(a, b, tol=1e-8):
    """The two results have the same real solutions."""
    return len(a.real) == len(b.real) and within(a, b, tol)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer reference runs and a shorter trajectory")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    m = runtime.load(MODEL)
    fast = vgt.Solver(m, method="fast")   # also puts OpenBLAS on one thread
    cpath = vgt.Solver(m, method="c")     # all in runtime C: Ehrlich-Aberth on det (18), C recovery
    cpath.seed_roots()                    # one-time per solver (roots and solutions at the model's own pose)
    elim = vgt.Solver(m, method="c")      # the same without the homotopy: Ehrlich-Aberth on det (18) cold
    elim.homotopy = False
    elim.seed_roots()
    ref = vgt.Solver(m, method="reference")
    prev = vgt.Solver(m, method="reference", offsets=vgt.PREVIOUS_OFFSETS)   # the path before this one
    nat = vgt.Native(m)
    rng = np.random.default_rng(2001)
    reps = 20
    ref_reps = 3 if args.quick else 10

    A = rng.normal(size=(128, 128))
    sla.eigvals(A)
    eigs = []
    for _ in range(reps):
        t0 = time.perf_counter()
        sla.eigvals(A, check_finite=False)
        eigs.append(time.perf_counter() - t0)
    eig = float(np.median(eigs))

    def eig_once():
        t0 = time.perf_counter()
        sla.eigvals(A, check_finite=False)
        return time.perf_counter() - t0

    def timed(f, samples):
        """f(), after one eigensolve timed into samples: a shared machine's load moves both alike, so the
        ratios of the C path below are to the eig samples taken among its own runs."""
        samples.append(eig_once())
        return f()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        fast.solve(m.metadata["pose"])                                   # warm-up
        paper = [fast.solve(m.metadata["pose"]) for _ in range(reps)]
        paper_ref = [ref.solve(m.metadata["pose"]) for _ in range(ref_reps)]
        paper_prev = [prev.solve(m.metadata["pose"]) for _ in range(ref_reps)]
    poses = [random_pose(rng) for _ in range(20)]
    rand = [fast.solve(T) for T in poses]
    rand_ref = [ref.solve(T) for T in poses[:ref_reps]]
    rand_prev = [prev.solve(T) for T in poses[:ref_reps]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        cpath.solve(m.metadata["pose"])
        eig_pc, eig_rc, eig_e, eig_w = [], [], [], []
        paper_c = [timed(lambda: cpath.solve(m.metadata["pose"]), eig_pc) for _ in range(reps)]
    rand_c = [timed(lambda: cpath.solve(T), eig_rc) for T in poses]
    rand_e = [timed(lambda: elim.solve(T), eig_e) for T in poses]
    eig_pc, eig_rc, eig_e = (float(np.median(x)) for x in (eig_pc, eig_rc, eig_e))
    t_rand_e = float(np.median([r.seconds for r in rand_e]))
    stages_e = {k: float(np.median([r.stats["stages_s"][k] for r in rand_e])) for k in STAGES}
    e_agree = all(same_real(a, b) for a, b in zip(rand_e, rand))
    e_evals = float(np.median([r.stats["aberth"]["evaluations"] for r in rand_e]))
    e_sweeps = float(np.median([r.stats["aberth"]["sweeps"] for r in rand_e]))
    t_paper_c = float(np.median([r.seconds for r in paper_c]))
    t_rand_c = float(np.median([r.seconds for r in rand_c]))
    t_rand_c_max = float(max(r.seconds for r in rand_c))
    stages_c = {k: float(np.median([r.stats["stages_s"][k] for r in rand_c])) for k in STAGES}
    c_agree = same_real(paper_c[0], paper[0]) and all(same_real(a, b) for a, b in zip(rand_c, rand))
    c_complete = sum(len(r.solutions) == 128 for r in paper_c + rand_c)
    c_fallback = sum(bool(r.stats.get("fallback")) for r in paper_c + rand_c)
    hom = [r.stats["homotopy"] for r in rand_c if r.stats.get("start") == "homotopy"]
    c_homotopy = len(hom)
    c_steps = float(np.median([h["steps"] for h in hom])) / 128 if hom else float("nan")
    c_evals = float(np.median([h["evaluations"] for h in hom])) / 128 if hom else float("nan")
    c_retracked = sum(h["retracked"] for h in hom)
    # warm starts along a smooth trajectory (0.05 mm and 0.2 mrad a step) from a random pose
    nw = 20 if args.quick else 60
    Tw0 = random_pose(rng)
    w_prev = cpath.solve(Tw0)
    warm, w_start, w_cont, w_pred, w_ok = [], [], [], [], True
    for i in range(1, nw + 1):
        T = Tw0.copy()
        c_, s_ = np.cos(2e-4 * i), np.sin(2e-4 * i)
        T[:3, :3] = Tw0[:3, :3] @ np.array([[c_, -s_, 0], [s_, c_, 0], [0, 0, 1]])
        T[:3, 3] += [0.05 * i * 0.6, -0.05 * i * 0.5, 0.05 * i * 0.62]
        w_prev = timed(lambda: cpath.solve(T, warm=w_prev), eig_w)
        warm.append(w_prev.seconds)
        w_start.append(w_prev.stats["start"])
        w_cont.append(w_prev.stats.get("continue_s", float("nan")))
        w_pred.append(w_prev.stats.get("predictor", "-"))
        if i % 10 == 0:     # the lazily built lists of the warm step, checked
            w_ok = (w_ok and same_real(w_prev, fast.solve(T)) and len(w_prev.solutions) == 128
                    and len({tuple(np.round(np.exp(1j * s.angles), 7)) for s in w_prev.solutions}) == 128)
    t_warm = float(np.median(warm))
    t_cont = float(np.median(w_cont))
    eig_w = float(np.median(eig_w))
    t_warm_mean = float(np.mean(warm))
    continued = w_start.count("continued")
    t_paper = float(np.median([r.seconds for r in paper]))
    t_rand = float(np.median([r.seconds for r in rand]))
    t_rand_max = float(max(r.seconds for r in rand))
    t_ref = float(np.median([r.seconds for r in paper_ref]))
    t_rand_ref = float(np.median([r.seconds for r in rand_ref]))
    t_prev = float(np.median([r.seconds for r in paper_prev]))
    t_rand_prev = float(np.median([r.seconds for r in rand_prev]))
    stages = {k: float(np.median([r.stats["stages_s"][k] for r in paper])) for k in STAGES}
    stages_rand = {k: float(np.median([r.stats["stages_s"][k] for r in rand])) for k in STAGES}
    results = paper + rand
    worst = max(max((s.residual for s in r.real), default=0.0) for r in results)
    complete = sum(r.complex_count == 128 and len(r.solutions) == 128 for r in results)
    agree = all(same_real(paper[0], r) for r in paper_ref) and all(
        same_real(a, b) for a, b in zip(rand, rand_ref))
    prev_runs = list(zip([paper[0]] * len(paper_prev), paper_prev)) + list(zip(rand, rand_prev))
    prev_within = all(within(c, a) for a, c in prev_runs)
    prev_complete = sum(len(c.solutions) == 128 for _, c in prev_runs)
    prev_fewer = sum(len(c.real) < len(a.real) for a, c in prev_runs)
    under = sum(r.seconds < 0.020 for r in results)
    cond = [r.stats["cond_H"] for r in rand]
    cond_prev = [r.stats["cond_H"] for r in rand_prev]
    standard = sum(r.stats["eigenproblem"] == "standard" for r in results)

    # tracking: a smooth 20,000-pose trajectory from the paper pose, on its best-conditioned branch
    r0 = paper[0]
    start = max((s for s in r0.real if s.feasible), key=lambda s: s.lengths.min())
    n = 2000 if args.quick else 20000
    traj = np.repeat(r0.pose[None], n, axis=0)
    traj[:, 0, 3] += 1.5 * np.sin(np.linspace(0, 2 * np.pi, n))
    traj[:, 2, 3] += np.linspace(0, -1.0, n)
    nat.track(traj[:10], start.angles)
    t0 = time.perf_counter()
    q, L, status = nat.track(traj, start.angles)
    step = (time.perf_counter() - t0) / n
    Q = np.repeat(start.angles[None], n, axis=0)
    m.constraint_residual(traj, Q)
    t0 = time.perf_counter()
    m.constraint_residual(traj, Q)
    kernel = (time.perf_counter() - t0) / n

    out = {
        "all_solutions_paper_pose_ms": t_paper * 1e3, "all_solutions_random_pose_ms": t_rand * 1e3,
        "all_solutions_random_pose_max_ms": t_rand_max * 1e3,
        "stages_paper_pose_ms": {k: v * 1e3 for k, v in stages.items()},
        "stages_random_pose_ms": {k: v * 1e3 for k, v in stages_rand.items()},
        "reference_paper_pose_ms": t_ref * 1e3, "reference_random_pose_ms": t_rand_ref * 1e3,
        "speedup_paper": t_ref / t_paper, "speedup_random": t_rand_ref / t_rand,
        "previous_paper_pose_ms": t_prev * 1e3, "previous_random_pose_ms": t_rand_prev * 1e3,
        "speedup_vs_previous_paper": t_prev / t_paper, "speedup_vs_previous_random": t_rand_prev / t_rand,
        "eig128_baseline_ms": eig * 1e3, "ratio_paper_to_eig": t_paper / eig, "ratio_random_to_eig": t_rand / eig,
        "runs_under_20ms": under, "runs": len(results), "complete_128": complete,
        "fast_matches_reference": agree, "previous_within_fast": prev_within,
        "previous_complete_128": prev_complete, "previous_runs": len(prev_runs),
        "previous_runs_with_fewer_real": prev_fewer, "cond_H_random_median": float(np.median(cond)),
        "cond_H_random_max": float(max(cond)), "standard_eigenproblems": standard,
        "cond_H_previous_offsets_median": float(np.median(cond_prev)),
        "paper_real_solutions": len(r0.real), "paper_complex_count": r0.complex_count,
        "max_residual_mm": worst,
        "tracking_step_us": step * 1e6, "residual_kernel_us": kernel * 1e6, "ratio_step_to_kernel": step / kernel,
        "tracking_steps_converged": int((status == 0).sum()), "tracking_steps": n,
        "c_paper_pose_ms": t_paper_c * 1e3, "c_random_pose_ms": t_rand_c * 1e3,
        "c_random_pose_max_ms": t_rand_c_max * 1e3, "c_stages_random_ms": {k: v * 1e3 for k, v in stages_c.items()},
        "c_ratio_random_to_eig": t_rand_c / eig_rc, "c_ratio_paper_to_eig": t_paper_c / eig_pc,
        "eig128_interleaved_ms": {"c_paper": eig_pc * 1e3, "c_random": eig_rc * 1e3, "eliminant": eig_e * 1e3,
                                  "warm": eig_w * 1e3},
        "c_same_real_as_fast": c_agree, "c_complete_128": c_complete, "c_runs": len(paper_c + rand_c),
        "c_fallbacks": c_fallback, "c_homotopy_solves": c_homotopy, "c_homotopy_steps_per_path": c_steps,
        "c_homotopy_evaluations_per_path": c_evals, "c_homotopy_retracked_paths": c_retracked,
        "eliminant_random_pose_ms": t_rand_e * 1e3, "eliminant_ratio_random_to_eig": t_rand_e / eig_e,
        "eliminant_stages_random_ms": {k: v * 1e3 for k, v in stages_e.items()}, "eliminant_same_real_as_fast": e_agree,
        "eliminant_evaluations_median": e_evals, "eliminant_sweeps_median": e_sweeps,
        "warm_ms_median": t_warm * 1e3, "warm_ms_mean": t_warm_mean * 1e3, "warm_ratio_to_eig": t_warm / eig_w,
        "warm_continuation_c_ms": t_cont * 1e3, "warm_continuation_ratio_to_eig": t_cont / eig_w,
        "warm_continued": continued, "warm_steps": nw, "warm_same_real_as_fast": w_ok,
    }
    fmt = lambda st: ", ".join(f"{k.replace('_', ' ')} {v * 1e3:.2f}" for k, v in st.items())
    print(f"all IK solutions, paper pose   : {t_paper * 1e3:8.2f} ms  median of {reps} ({t_paper / eig:4.1f} x one "
          f"128x128 eig = {eig * 1e3:.2f} ms; reference NumPy path {t_ref * 1e3:.1f} ms = {t_ref / t_paper:.1f} x "
          f"slower); {len(r0.real)} real of {r0.complex_count}")
    print(f"  stages [ms]                  : {fmt(stages)}")
    print(f"all IK solutions, random poses : {t_rand * 1e3:8.2f} ms  median of 20 poses, max {t_rand_max * 1e3:.2f} ms "
          f"({t_rand / eig:4.1f} x eig; reference {t_rand_ref * 1e3:.1f} ms on {ref_reps} of them = "
          f"{t_rand_ref / t_rand:.1f} x slower)")
    print(f"  stages [ms]                  : {fmt(stages_rand)}")
    print(f"previous path (NumPy, previous offsets): paper pose {t_prev * 1e3:.1f} ms = {t_prev / t_paper:.1f} x, "
          f"random poses {t_rand_prev * 1e3:.1f} ms on {ref_reps} of them = {t_rand_prev / t_rand:.1f} x slower")
    print(f"under 20 ms: {under}/{len(results)} runs; 128 distinct solutions: {complete}/{len(results)}; "
          f"same real solutions as the reference "
          f"path: {'yes' if agree else 'NO'}")
    print(f"previous path: 128 distinct in {prev_complete}/{len(prev_runs)} runs, fewer real solutions than fast in "
          f"{prev_fewer}; every real solution it finds is one of fast's: {'yes' if prev_within else 'NO'}")
    print(f"cond(H) of (18), random poses: median {np.median(cond):.1e}, max {max(cond):.1e}; standard "
          f"eigenproblem in {standard}/{len(results)} runs (QZ in the others); with the previous offsets: median "
          f"{np.median(cond_prev):.1e} on {ref_reps} poses")
    print(f"max residual of a reported solution: {worst:.1e} mm")
    print(f"all in C (method c), paper pose: {t_paper_c * 1e3:8.2f} ms  median of {reps} ({t_paper_c / eig_pc:4.2f} x eig "
          f"= {eig_pc * 1e3:.2f} ms timed among these runs; the paper pose is the homotopy's own start pose)")
    print(f"all in C (method c), random    : {t_rand_c * 1e3:8.2f} ms  median of 20 poses, max {t_rand_c_max * 1e3:.2f} ms "
          f"({t_rand_c / eig_rc:4.2f} x eig = {eig_rc * 1e3:.2f} ms timed among these runs; fast {t_rand * 1e3:.2f} ms "
          f"= {t_rand / eig:4.2f} x eig)")
    print(f"  stages [ms]                  : {fmt(stages_c)}  (roots: the homotopy from the model pose's solutions "
          f"in {c_homotopy}/{len(rand_c)} random poses, median {c_steps:.1f} steps, {c_evals:.1f} evaluations a path; "
          f"{c_retracked} paths tracked again)")
    print(f"  128 distinct: {c_complete}/{len(paper_c + rand_c)}; Python fallback recovery in {c_fallback}; same real "
          f"solutions as fast: {'yes' if c_agree else 'NO'}")
    print(f"  eliminant instead (no homotopy): {t_rand_e * 1e3:8.2f} ms median ({t_rand_e / eig_e:4.2f} x eig); stages [ms] "
          f"{fmt(stages_e)} (Ehrlich-Aberth, median {e_sweeps:.0f} sweeps, {e_evals:.0f} evaluations of det'/det); "
          f"same real solutions as fast: {'yes' if e_agree else 'NO'}")
    print(f"warm-started along a trajectory: {t_warm * 1e3:8.2f} ms  median of {nw} steps (mean {t_warm_mean * 1e3:.2f} ms, "
          f"{t_warm / eig_w:4.3f} x eig = {eig_w * 1e3:.2f} ms timed among these steps); {continued}/{nw} continued "
          f"by Newton alone (the one C call in it, k_ij + continuation + real polish: {t_cont * 1e3:.2f} ms = "
          f"{t_cont / eig_w:.3f} x eig; predictors {dict(sorted(Counter(w_pred).items()))}); "
          f"same real solutions as "
          f"fast: {'yes' if w_ok else 'NO'}")
    print(f"tracking step (C)              : {step * 1e6:8.2f} us  ({step / kernel:5.1f} x one residual+Jacobian "
          f"kernel = {kernel * 1e6:.2f} us); {int((status == 0).sum())}/{n} converged")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return 0 if agree and prev_within and complete == len(results) and c_agree and e_agree and w_ok else 1


if __name__ == "__main__":
    sys.exit(main())
