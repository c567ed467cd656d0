"""Inverse kinematics of the Toz 2017 arm: time per solve, success and error of

  - the paper's Ant Lion Optimizer in C (runtime/c/alo.c) and in NumPy (runtime/serial/baseline_alo_numpy.py), one run of the
    paper's protocol (40 ants, 80 iterations) per solve, on the paper's five targets;
  - Levenberg-Marquardt in C (runtime/c/serial_ik.c), position only and full pose, on the five targets and on
    10,000 seeded random reachable poses (FK of joint vectors uniform in the limits), per solve timed in C
    (bench/c/ik_timing.c) and through the Python batch API;
  - roboticstoolbox-python's C++ ``ik_LM`` on the same robot (built from the same model file) and targets, as a
    peer, when it installs from PyPI.

Ratios are to mechgen's LM full-pose solve in C. Usage: bench_ik.py [--quick] [--no-peer] [--json FILE]
"""
from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import runtime  # noqa: E402
from runtime.serial import baseline_alo_numpy as alo_numpy  # noqa: E402
from runtime.build import CFLAGS  # noqa: E402
from runtime.serial.ik import Solver  # noqa: E402

MODEL = "toz2017_offset_wrist"
FLAGS = [f for f in CFLAGS if f not in ("-fPIC", "-shared")]
TABLE_SIZES = (64, 256)   # seed tables (Solver.set_seed_table) measured beside the home start
ALO_OK = 1e-2          # an ALO "success": final error below this many model units (the paper's mean is ~1e-2 cm)


def build_driver(model, tmp: Path) -> Path:
    name = model.name
    exe = tmp / f"ik_timing_{name}"
    src = ROOT / "runtime" / "c"
    subprocess.run(["cc", *FLAGS, f"-DFK_POSE={name}_fk_pose", f"-DFK_POSITION={name}_fk_position",
                    f"-DJACOBIAN={name}_jacobian_geometric", f"-DFK_POSE_JACOBIAN={name}_fk_pose_jacobian", f"-I{src}", str(ROOT / "bench/c/ik_timing.c"),
                    str(src / "serial_ik.c"), str(src / "alo.c"), str(src / "rng.c"), str(model.directory / f"{name}.c"), "-o", str(exe),
                    "-lm"], check=True)
    return exe


def lm_in_c(exe: Path, solver: Solver, dim: int, targets: np.ndarray, nearest: int, tmp: Path,
            kernels: dict | None = None, table: int = 0) -> dict:
    """Solve each target once untimed, then once timed, in C; verify the answers by FK here. With ``kernels`` (a
    dict), also time the generated kernels alone in C at the answers (ns a call) into it. ``table``: the size of
    the seed table (Solver.set_seed_table) given to the C solver; its search alone is timed into the result."""
    n = solver.n
    inp, out, kern, seeds = tmp / "in.bin", tmp / "out.bin", tmp / "kernels.bin", tmp / "seeds.bin"
    np.concatenate([solver.lower, solver.upper, solver.revolute.astype(float), solver.home,
                    targets.reshape(-1)]).astype(np.float64).tofile(inp)
    extra = [str(kern)] if kernels is not None else []
    if table:
        solver.set_seed_table(table)
        np.concatenate([[table], solver._seed_q.ravel(), solver._seed_pose.ravel()]).tofile(seeds)
        solver.set_seed_table(0)
        extra = (extra or ["-"]) + [str(seeds)]
    run = subprocess.run([str(exe), str(dim), str(n), str(len(targets)), str(nearest), str(inp), str(out)] + extra,
                         check=True, capture_output=True, text=True)
    search = [float(w.split()[1]) for w in run.stdout.splitlines() if w.startswith("table_search_ns")]
    if kernels is not None:
        kernels.update(zip(("fk_pose", "jacobian_geometric", "fk_pose_jacobian"), np.fromfile(kern).tolist()))
    r = np.fromfile(out).reshape(len(targets), 5 + n)
    q = r[:, 5:]
    T = solver.model.fk_pose(q)
    p_target = targets[:, :3, 3] if dim == 6 else targets
    pos = np.linalg.norm(T[:, :3, 3] - p_target, axis=1)
    ori = None
    if dim == 6:
        from scipy.spatial.transform import Rotation
        ori = np.linalg.norm(Rotation.from_matrix(np.einsum("nij,nkj->nik", targets[:, :3, :3],
                                                            T[:, :3, :3])).as_rotvec(), axis=1)
    res = summary(r[:, 0], r[:, 1] > 0, pos, ori, iterations=r[:, 4])
    res["mean_iterations"] = float(np.mean(r[:, 4]))
    if search:
        res["table_search_ns"] = search[0]
    return res


def summary(seconds, success, pos, ori=None, iterations=None) -> dict:
    seconds, pos = np.asarray(seconds), np.asarray(pos)
    err = pos if ori is None else np.maximum(pos, ori)
    ok = np.asarray(success, bool)
    return {"count": int(len(seconds)), "median_us": float(np.median(seconds) * 1e6),
            "mean_us": float(np.mean(seconds) * 1e6), "p90_us": float(np.percentile(seconds, 90) * 1e6),
            "p99_us": float(np.percentile(seconds, 99) * 1e6),
            "success": float(ok.mean()), "below_1e-9": float(np.mean(err < 1e-9)),
            "median_position_error": float(np.median(pos)), "max_position_error_ok": float(pos[ok].max()) if ok.any()
            else None, "max_orientation_error_ok": float(ori[ok].max()) if ori is not None and ok.any() else None,
            "median_iterations": float(np.median(iterations)) if iterations is not None else None}


def alo_c(solver: Solver, targets, runs: int) -> dict:
    seconds, errors = [], []
    for p in targets:
        e, _, _, s = solver.alo_study(p, runs=runs, seed=0)
        errors.extend(e)
        seconds.extend([s / runs] * runs)
    errors = np.array(errors)
    return summary(seconds, errors < ALO_OK, errors)


def alo_python(solver: Solver, targets, runs: int) -> dict:
    seconds, errors = [], []
    for p in targets:
        f = alo_numpy.position_objective(solver.model, p)
        for seed in range(runs):
            t0 = time.perf_counter()
            _, e, _ = alo_numpy.alo(f, solver.lower, solver.upper, seed=seed)
            seconds.append(time.perf_counter() - t0)
            errors.append(e)
    errors = np.array(errors)
    return summary(seconds, errors < ALO_OK, errors)


def batch_api(solver: Solver, targets) -> dict:
    solver.solve_batch(targets[:10])
    b = solver.solve_batch(targets)
    per = b.seconds / len(targets)
    res = summary(np.full(len(targets), per), b.success, b.position_error,
                  b.orientation_error if targets.ndim == 3 else None, b.iterations)
    res["mean_iterations"] = float(np.mean(b.iterations))
    res["restarted"] = float(np.mean(b.attempts > 1))
    return res


# ---- the peer: roboticstoolbox-python ----------------------------------------------------------------------------

def import_rtb():
    """roboticstoolbox, installed into this interpreter's environment from PyPI if missing; None if impossible."""
    try:
        return importlib.import_module("roboticstoolbox")
    except ImportError:
        pass
    print("installing roboticstoolbox-python (bench/requirements-peer.lock) for the peer comparison ...",
          file=sys.stderr, flush=True)
    res = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check",
                          "-r", str(ROOT / "bench" / "requirements-peer.lock"),
                          "-c", str(ROOT / "requirements.lock")], capture_output=True, text=True)
    if res.returncode != 0:
        print(f"skipping the roboticstoolbox peer: pip install failed: {res.stderr.strip()[-300:]}",
              file=sys.stderr)
        return None
    try:
        importlib.invalidate_caches()
        return importlib.import_module("roboticstoolbox")
    except Exception as e:     # an installed package that does not import is a skipped peer, not a failure
        print(f"skipping the roboticstoolbox peer: import failed: {e}", file=sys.stderr)
        return None


def rtb_robot(rtb, solver: Solver):
    """The same arm as a roboticstoolbox DHRobot, from the same model file."""
    from derive.model import load_model
    from derive.serial import read_chain
    model = load_model(ROOT / solver.model.manifest["source"], root=ROOT)
    convention, joints, base, tool, _ = read_chain(model)
    links = []
    for j in joints:
        kw = {"alpha": float(j["alpha"]), "a": float(j["a"]), "qlim": list(map(float, j["limits"]))}
        if j["type"] == "revolute":
            cls = rtb.RevoluteMDH if convention == "modified" else rtb.RevoluteDH
            links.append(cls(d=float(j["d"]), offset=float(j["theta"]), **kw))
        else:
            cls = rtb.PrismaticMDH if convention == "modified" else rtb.PrismaticDH
            links.append(cls(theta=float(j["theta"]), offset=float(j["d"]), **kw))
    robot = rtb.DHRobot(links, name=solver.model.name)
    robot.base = np.array(base.tolist(), dtype=float)
    robot.tool = np.array(tool.tolist(), dtype=float)
    return robot


def rtb_peer(rtb, solver: Solver, poses: np.ndarray, tol: float) -> dict:
    ets = rtb_robot(rtb, solver).ets()
    np.testing.assert_allclose(ets.eval(solver.home), solver.model.fk_pose(solver.home), atol=1e-9)
    seconds, ok, pos, ori = [], [], [], []
    from scipy.spatial.transform import Rotation
    for T in poses[:5]:
        ets.ik_LM(T, q0=solver.home, tol=tol)
    for T in poses:
        t0 = time.perf_counter()
        sol = ets.ik_LM(T, q0=solver.home, ilimit=30, slimit=100, tol=tol)
        seconds.append(time.perf_counter() - t0)
        A = ets.eval(sol.q)
        ok.append(bool(sol.success))
        pos.append(np.linalg.norm(A[:3, 3] - T[:3, 3]))
        ori.append(np.linalg.norm(Rotation.from_matrix(T[:3, :3] @ A[:3, :3].T).as_rotvec()))
    return summary(seconds, ok, pos, np.array(ori))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1,000 random poses and fewer ALO runs")
    ap.add_argument("--no-peer", action="store_true", help="skip roboticstoolbox-python")
    ap.add_argument("--json", type=Path, default=ROOT / "out" / "bench_ik.json", help="where to write results")
    args = ap.parse_args()
    count = 1000 if args.quick else 10000

    m = runtime.load(MODEL)
    s = Solver(m)
    paper = np.array([t["position"] for t in m.metadata["targets"]])
    rng = np.random.default_rng(0)
    q = rng.uniform(s.lower, s.upper, (count, s.n))
    poses = m.fk_pose(q)
    positions = np.ascontiguousarray(poses[:, :3, 3])
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        exe = build_driver(m, tmp)
        rows["ALO, C (1 run of the protocol)"] = alo_c(s, paper, 6 if args.quick else 30)
        rows["ALO, NumPy (1 run)"] = alo_python(s, paper, 1 if args.quick else 3)
        rows["LM position, C, paper targets"] = lm_in_c(exe, s, 3, paper, 1, tmp)
        rows["LM position, C, random"] = lm_in_c(exe, s, 3, positions, 1, tmp)
        rows["LM position (no nearest step), C, random"] = lm_in_c(exe, s, 3, positions, 0, tmp)
        kernels = {}
        rows["LM pose, C, random"] = lm_in_c(exe, s, 6, poses, 1, tmp, kernels)
        for k in TABLE_SIZES:
            rows[f"LM pose, C, random, seed table K={k}"] = lm_in_c(exe, s, 6, poses, 1, tmp, table=k)
        rows["LM pose, batch API from Python, random"] = batch_api(s, poses)
        rows["LM position, batch API from Python, random"] = batch_api(s, positions)
    peer = None if args.no_peer else import_rtb()
    if peer is None and not args.no_peer:
        print("roboticstoolbox-python unavailable: no peer row", file=sys.stderr)
    elif peer is not None:
        k = min(count, 2000)
        rows["roboticstoolbox ik_LM pose (tol 1e-6, its default), random"] = rtb_peer(peer, s, poses[:k], 1e-6)
        rows["roboticstoolbox ik_LM pose (tol 1e-20, ~1e-10 error), random"] = rtb_peer(peer, s, poses[:k], 1e-20)

    base = rows["LM pose, C, random"]["median_us"]
    print(f"IK benchmark, {MODEL}: {len(paper)} paper targets, {count} random reachable poses "
          f"(ratios: median time / median of 'LM pose, C, random')")
    print(f"{'':62s}{'median':>12s}{'mean':>12s}{'p99':>12s}{'success':>9s}{'err<1e-9':>9s}{'med. err':>10s}"
          f"{'ratio':>9s}{'max err ok':>12s}{'max rad ok':>12s}{'med. it':>8s}")

    def fmt(x):
        return "-" if x is None else f"{x:.1e}"

    def us(x):
        return f"{x:9.2f} us" if x < 1e4 else f"{x / 1e3:9.2f} ms"

    for name, r in rows.items():
        med = r["median_us"]
        print(f"{name:62s}{us(med):>12s}{us(r['mean_us']):>12s}{us(r['p99_us']):>12s}{r['success'] * 100:8.2f}%"
              f"{r['below_1e-9'] * 100:8.2f}%{r['median_position_error']:10.1e}{med / base:9.1f}"
              f"{fmt(r['max_position_error_ok']):>12s}{fmt(r['max_orientation_error_ok']):>12s}"
              f"{'-' if r['median_iterations'] is None else format(r['median_iterations'], '.0f'):>8s}")
    for k in TABLE_SIZES:
        r = rows[f"LM pose, C, random, seed table K={k}"]
        print(f"seed table K={k}: {r['mean_iterations']:.1f} trials a solve on average (home start: "
              f"{rows['LM pose, C, random']['mean_iterations']:.1f}), the table search {r['table_search_ns']:.0f} ns "
              f"a solve (timed alone in C)")
    pb = rows["LM pose, batch API from Python, random"]
    print(f"LM pose: {pb['mean_iterations']:.1f} trials a solve on average, {pb['mean_us'] / pb['mean_iterations']:.2f} us "
          f"a trial (batch time / trials), {pb['restarted'] * 100:.1f} % of the poses needed a restart")
    print("generated kernels alone in C at the answers, ns a call: "
          + ", ".join(f"{k} {v:.0f}" for k, v in kernels.items()))
    print("success: LM converged to 1e-11 (position and orientation); ALO final error < 1e-2 cm; "
          "roboticstoolbox: its own success flag; max err / max rad ok: largest position (model units) and "
          "orientation (rad) error of the successes, checked by FK outside the solver")
    if any(k.startswith("roboticstoolbox") for k in rows):
        for k in rows:
            if k.startswith("roboticstoolbox"):
                print(f"LM pose, C is {rows[k]['median_us'] / base:.1f}x faster (median) than {k}")
                for t in TABLE_SIZES:
                    name = f"LM pose, C, random, seed table K={t}"
                    print(f"{name} is {rows[k]['median_us'] / rows[name]['median_us']:.1f}x faster (median) "
                          f"than {k}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"model": MODEL, "random_poses": count, "rows": rows, "kernels_ns": kernels},
                                    indent=2))
    print(f"wrote {args.json.relative_to(ROOT) if args.json.is_relative_to(ROOT) else args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
