"""Triple-octahedron VGT (Xu et al. 2001): wall time of

  - all inverse-kinematics solutions of one pose (runtime/vgt.py: generated C for k_ij and the
    elimination coefficients, the 128x128 eigenproblem, back-substitution and Newton), on the paper's
    pose and on seeded random poses; baseline: one LAPACK eigenvalue solve of a 128x128 matrix, the
    irreducible core of the method, timed in the same run;
  - one branch-tracking step in C (runtime/c/vgt.c, a controller's per-cycle call), timed over a
    trajectory of 20,000 poses in one C call; baseline: one evaluation of the generated
    constraint_residual (residual + Jacobian), timed as a batch.

Usage: bench_vgt.py [--quick] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg as sla

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import runtime  # noqa: E402
from runtime import vgt  # noqa: E402

MODEL = "xu2001_triple_octahedron"


def random_pose(rng):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.3).as_matrix()
    T[:3, 3] = [rng.normal() * 5, rng.normal() * 5, 55 + rng.normal() * 4]
    return T


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    m = runtime.load(MODEL)
    solver = vgt.Solver(m)            # also puts OpenBLAS on one thread
    nat = vgt.Native(m)
    rng = np.random.default_rng(2001)
    reps = 5 if args.quick else 20

    A = rng.normal(size=(128, 128))
    sla.eigvals(A)
    t0 = time.perf_counter()
    for _ in range(reps):
        sla.eigvals(A, check_finite=False)
    eig = (time.perf_counter() - t0) / reps

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vgt.PoseWarning)
        paper = [solver.solve(m.metadata["pose"]) for _ in range(reps)]
    poses = [random_pose(rng) for _ in range(reps)]
    rand = [solver.solve(T) for T in poses]
    t_paper = np.median([r.seconds for r in paper])
    t_rand = np.median([r.seconds for r in rand])
    worst = max(max((s.residual for s in r.real), default=0.0) for r in paper + rand)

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
        "eig128_baseline_ms": eig * 1e3, "ratio_paper_to_eig": t_paper / eig, "ratio_random_to_eig": t_rand / eig,
        "paper_real_solutions": len(r0.real), "paper_complex_count": r0.complex_count,
        "max_residual_mm": worst,
        "tracking_step_us": step * 1e6, "residual_kernel_us": kernel * 1e6, "ratio_step_to_kernel": step / kernel,
        "tracking_steps_converged": int((status == 0).sum()), "tracking_steps": n,
    }
    print(f"all IK solutions, paper pose   : {t_paper * 1e3:8.2f} ms  ({t_paper / eig:5.1f} x one 128x128 eig "
          f"= {eig * 1e3:.2f} ms); {len(r0.real)} real of {r0.complex_count}")
    print(f"all IK solutions, random poses : {t_rand * 1e3:8.2f} ms  ({t_rand / eig:5.1f} x eig)  [median of {reps}]")
    print(f"max residual of a reported solution: {worst:.1e} mm")
    print(f"tracking step (C)              : {step * 1e6:8.2f} us  ({step / kernel:5.1f} x one residual+Jacobian "
          f"kernel = {kernel * 1e6:.2f} us); {int((status == 0).sum())}/{n} converged")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
