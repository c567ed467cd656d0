"""All IK solutions of 6R arms (runtime/c/serial_ik_all.c) against one LM full-pose solve (runtime/c/serial_ik.c) in
the same run, and against the peers that install from the package index: ssik (all solutions, Raghavan-Roth /
subproblems), ik-geo (general 6R search) and roboticstoolbox-python (one solution, its C++ ik_LM). Per-pose median and p99
wall times of single calls, ratios to LM and to ours, completeness (the LM solution and ssik's solutions among ours).
Both solvers are timed twice, alternately on each pose: through the Python API (each call's `seconds`: the C call
with cffi's argument conversion, as a Python user sees it) and in C (bench/c/ik_all_timing.c: the solves alone, as
a controller calling the generated code sees them; the interpreter's ~4 us a call is then in neither).

    .venv/bin/python bench/bench_ik_all.py [--poses N] [--peer-poses M] [--no-peer] [--json]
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
sys.path.insert(1, str(ROOT / "bench"))    # bench_ik: the roboticstoolbox arm from a model file

import runtime  # noqa: E402
from runtime.build import CFLAGS  # noqa: E402
from runtime.serial.ik import Solver  # noqa: E402
from runtime.serial.ik_all import AllSolver, singular_configurations  # noqa: E402

ARMS = ["toz2017_offset_wrist", "puma560", "ur5", "kr5", "tests/models/general6r_standard.toml"]


def wrapped(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def contains(sols, q, tol=1e-6):
    return any(np.max(np.abs(wrapped(np.asarray(s) - q))) < tol for s in sols)


def stats(times):
    t = np.asarray(times) * 1e6
    return {"median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99))}


_installed = {"tried": False}


def import_peer(name):
    """A peer module, installed into this interpreter's environment from bench/requirements-peer.lock if missing."""
    try:
        return importlib.import_module(name)
    except ImportError:
        pass
    if not _installed["tried"]:
        _installed["tried"] = True
        print("installing the benchmark peers (bench/requirements-peer.lock) ...", file=sys.stderr, flush=True)
        res = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check",
                              "-r", str(ROOT / "bench" / "requirements-peer.lock"),
                              "-c", str(ROOT / "requirements.lock")], capture_output=True, text=True)
        if res.returncode != 0:
            print(f"peer install failed: {res.stderr.strip()[-300:]}", file=sys.stderr)
    try:
        importlib.invalidate_caches()
        return importlib.import_module(name)
    except Exception as e:    # a peer that does not install or import is skipped, not a failure
        print(f"skipping the {name} peer: {e}", file=sys.stderr)
        return None


def chain_transforms(m):
    """[C0..C6] with FK = C0 Rz(q1) C1 ... Rz(q6) C6, from the same model file (derive/serial_ik6r.canonical)."""
    import sympy as sp
    from derive import serial, serial_ik6r
    from derive.model import load_model
    model = load_model(ROOT / m.manifest["source"], root=ROOT)
    conv, joints, base, tool, _ = serial.read_chain(model)
    return [np.array(sp.N(C), dtype=float) for C in serial_ik6r.canonical(conv, joints, base, tool)]


def c_timing(m, alls, lm, Ts) -> dict:
    """Both solvers timed in C (bench/c/ik_all_timing.c), alternately on each pose after a warm-up pass; then the
    all-solutions solver against its two baselines, alternately on each pose, in a pass of their own: every_root
    (every root by Ehrlich-Aberth, not the certified real roots) and the previous route (every_root and the angle
    kernels, not the (cos, sin) ones). The previous route against LM goes through ours (timed in both passes)."""
    src = ROOT / "runtime" / "c"
    flags = [f for f in CFLAGS if f not in ("-fPIC", "-shared")]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        exe, inp, out = tmp / "ik_all_timing", tmp / "in.bin", tmp / "out.bin"
        subprocess.run(["cc", *flags, f"-DMODEL={m.name}", f"-DN_ALT={int(alls._robot.n_alt)}", f"-I{src}",
                        str(ROOT / "bench" / "c" / "ik_all_timing.c"),
                        *(str(src / f) for f in ("serial_ik_all.c", "serial_ik.c", "roots.c", "linalg.c", "rng.c",
                                                 "mg_status.c")),
                        str(m.directory / f"{m.name}.c"), "-o", str(exe), "-lm"], check=True)
        np.concatenate([alls.lower, alls.upper, lm.home, [alls.reach, 1e-10],
                        np.asarray(Ts, dtype=float).ravel()]).astype(np.float64).tofile(inp)
        subprocess.run([str(exe), str(len(Ts)), str(inp), str(out)], check=True)
        r = np.fromfile(out).reshape(len(Ts), 9)
    return {"all": stats(r[:, 0]), "lm": stats(r[:, 1]), "every_root": stats(r[:, 4]), "previous": stats(r[:, 6]),
            "ratio_all_to_lm_median": float(np.median(r[:, 0]) / np.median(r[:, 1])),
            "ratio_all_to_every_root_median": float(np.median(r[:, 8]) / np.median(r[:, 4])),
            "ratio_all_to_previous_median": float(np.median(r[:, 8]) / np.median(r[:, 6])),
            "ratio_previous_to_lm_median": float(np.median(r[:, 6]) / np.median(r[:, 8]) *
                                                 np.median(r[:, 0]) / np.median(r[:, 1])),
            "mean_count": float(np.mean(r[:, 2])), "lm_success": float(np.mean(r[:, 3])),
            "every_root_same_counts": bool(np.all(r[:, 2] == r[:, 5])),
            "previous_same_counts": bool(np.all(r[:, 2] == r[:, 7]))}


def hard_poses(m, alls, qs, Ts, t_all_median, n=100, n_singular=20) -> dict:
    """The pick pose (the tool's z axis straight down, the positions of n benchmark poses, random yaw): flagged
    poses and the median time against the random poses' in this run; and n_singular configurations bisected onto
    det J = 0 (runtime.serial.ik_all.singular_configurations): flagged, two solutions within 2e-4 rad (a double
    solution listed twice), the configuration itself among the solutions."""
    rng = np.random.default_rng(4)
    down, flagged = [], 0
    for T in Ts[:n]:
        a = rng.uniform(-np.pi, np.pi)
        P = T.copy()
        P[:3, :3] = [[np.cos(a), np.sin(a), 0], [np.sin(a), -np.cos(a), 0], [0, 0, -1.0]]
        r = alls.solve(P)
        down.append(r.seconds)
        flagged += bool(r.flags)
    sing = {"poses": 0, "flagged": 0, "pairs_within_2e-4": 0, "found": 0, "degenerate": 0}
    for q in singular_configurations(m, n_singular, seed=7):
        r = alls.solve(np.asarray(m.fk_pose(q)).reshape(4, 4))
        sing["poses"] += 1
        sing["flagged"] += bool(r.flags)
        sing["degenerate"] += "degenerate" in r.flags
        sing["pairs_within_2e-4"] += sum(np.max(np.abs(wrapped(r.q[u] - r.q[v]))) < 2e-4
                                         for u in range(r.count) for v in range(u))
        sing["found"] += bool(r.count) and contains(r.q, q, 1e-4)
    return {"tool_down": {"poses": len(down), "flagged": flagged, **stats(down),
                          "ratio_to_random_median": float(np.median(down) * 1e6 / t_all_median)},
            "singular": sing}


def bench_arm(name, n_poses, n_peer, peers, seed=0):
    m = runtime.load(str(ROOT / name) if "/" in name else name)
    alls, lm = AllSolver(m), Solver(m)
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(m.metadata["limits"], dtype=float).T
    qs = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (n_poses, 6))
    Ts = np.asarray(m.fk_pose(qs)).reshape(-1, 4, 4)
    for T in Ts[:20]:                                 # warm-up
        alls.solve(T), lm.solve(pose=T)
    t_all, t_lm, counts, complete, lm_in, lm_ok = [], [], [], 0, 0, 0
    results = []
    for q, T in zip(qs, Ts):
        r = alls.solve(T)
        results.append(r)
        t_all.append(r.seconds)
        counts.append(r.count)
        complete += contains(r.q, q)
        l = lm.solve(pose=T)
        t_lm.append(l.seconds)
        if l.success:
            lm_ok += 1
            lm_in += contains(r.q, l.q)
    batch, secs = alls.solve_batch(Ts)
    row = {"arm": Path(name).stem, "poses": n_poses, "all": stats(t_all), "lm": stats(t_lm),
           "c": c_timing(m, alls, lm, Ts),
           "batch_mean_us": secs / n_poses * 1e6,
           "ratio_all_to_lm_median": float(np.median(t_all) / np.median(t_lm)),
           "generating_found": complete / n_poses, "lm_solution_found": lm_in / max(lm_ok, 1),
           "counts": np.bincount(counts, minlength=17).tolist(), "degree": results[0].degree,
           "certified_share": sum(r.certified for r in results) / sum(1 + r.fallback for r in results)}
    row["hard"] = hard_poses(m, alls, qs, Ts, row["all"]["median_us"])
    sub = slice(0, min(n_peer, n_poses))
    C = chain_transforms(m)
    if peers.get("ssik") is not None:
        ssik = peers["ssik"]
        try:
            arm = ssik.Manipulator.from_transforms(np.array(C))
            fk_ok = np.allclose(np.asarray(arm.fk(qs[0])), Ts[0], atol=1e-9)
            ts, same, found, fk_ok_sol, nsol = [], 0, 0, 0, 0
            for q, T, r in zip(qs[sub], Ts[sub], results[sub]):
                t0 = time.perf_counter()
                sols = arm.solve(T, respect_limits=False)
                ts.append(time.perf_counter() - t0)
                sq = [s.q for s in sols]
                nsol += len(sq)
                for x in sq:       # does the returned q reach the pose under the model's own FK?
                    F = np.asarray(m.fk_pose(np.asarray(x, dtype=float))).reshape(4, 4)
                    fk_ok_sol += np.abs(F - T).max() < 1e-6
                same += len({tuple(np.round(wrapped(x), 6)) for x in sq}) == r.count
                found += all(contains(r.q, x, 1e-5) for x in sq)
            row["ssik"] = {**stats(ts), "fk_agrees": bool(fk_ok), "same_count": same / len(ts),
                           "solutions_reaching_pose": fk_ok_sol / max(nsol, 1), "mean_solutions": nsol / len(ts),
                           "ssik_solutions_among_ours": found / len(ts),
                           "ratio_to_ours_median": float(np.median(ts) / np.median(t_all)),
                           "solver": str(arm.solver_name) if hasattr(arm, "solver_name") else ""}
        except Exception as e:     # noqa: BLE001  (a peer failing on an arm is reported, not fatal)
            row["ssik"] = {"error": f"{type(e).__name__}: {e}"[:200]}
    if peers.get("ik_geo") is not None:
        try:
            ik_geo = peers["ik_geo"]
            F, H, P = C[0].copy(), [], []
            origin = np.zeros(3)
            for i in range(6):
                H.append(F[:3, 2].tolist())
                P.append((F[:3, 3] - origin).tolist())
                origin = F[:3, 3].copy()
                F = F @ C[i + 1]
            P.append((F[:3, 3] - origin).tolist())
            Ts0 = np.asarray(m.fk_pose(np.zeros(6))).reshape(4, 4)
            robot = ik_geo.Robot.gen_six_dof(H, P)
            ts, found, nsol = [], 0, 0
            R0, _ = robot.forward_kinematics([0.0] * 6)
            K = Ts0[:3, :3].T @ np.asarray(R0)       # ik-geo's flange orientation at zero vs the model's
            for q, T, r in zip(qs[sub], Ts[sub], results[sub]):
                R = T[:3, :3] @ K
                t0 = time.perf_counter()
                sols = robot.get_ik(R.tolist(), T[:3, 3].tolist())
                ts.append(time.perf_counter() - t0)
                # ik-geo gives (q, is_ls): is_ls True marks a least-squares (approximate) solution
                exact = [np.asarray(s[0]) for s in sols if not s[1]] if sols and isinstance(sols[0], tuple) else \
                    [np.asarray(s) for s in sols]
                found += contains(exact, q, 1e-5)
                nsol += len(exact)
            row["ik_geo"] = {**stats(ts), "generating_found": found / len(ts), "mean_solutions": nsol / len(ts),
                             "ratio_to_ours_median": float(np.median(ts) / np.median(t_all))}
        except Exception as e:     # noqa: BLE001
            row["ik_geo"] = {"error": f"{type(e).__name__}: {e}"[:200]}
    if peers.get("rtb") is not None:
        try:   # one solution a pose (its C++ ik_LM from the home configuration), the arm built from the model file
            from bench_ik import rtb_robot
            ets = rtb_robot(peers["rtb"], lm).ets()
            np.testing.assert_allclose(ets.eval(lm.home), m.fk_pose(lm.home), atol=1e-9)
            for T in Ts[:5]:
                ets.ik_LM(T, q0=lm.home, tol=1e-10)
            ts, ok, among, worst = [], 0, 0, 0.0
            for T, r in zip(Ts[sub], results[sub]):
                t0 = time.perf_counter()
                sol = ets.ik_LM(T, q0=lm.home, ilimit=30, slimit=100, tol=1e-10)
                ts.append(time.perf_counter() - t0)
                if sol.success:    # its tol bounds 0.5 |e|^2: the pose is met to ~1e-5, so 1e-4 rad here
                    ok += 1
                    among += contains(r.q, np.asarray(sol.q), 1e-4)
                    worst = max(worst, float(np.abs(ets.eval(sol.q) - T).max()))
            row["rtb"] = {**stats(ts), "success": ok / len(ts), "solution_among_ours": among / max(ok, 1),
                          "largest_pose_error": worst, "ratio_to_ours_median": float(np.median(ts) / np.median(t_all))}
        except Exception as e:     # noqa: BLE001
            row["rtb"] = {"error": f"{type(e).__name__}: {e}"[:200]}
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--peer-poses", type=int, default=100)
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--arms", nargs="*", default=ARMS, help="model names or files (default: the five above)")
    args = ap.parse_args(argv)
    peers = {} if args.no_peer else {"ssik": import_peer("ssik"), "ik_geo": import_peer("ik_geo"),
                                     "rtb": import_peer("roboticstoolbox")}
    rows = [bench_arm(a, args.poses, args.peer_poses, peers) for a in args.arms]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print("through Python (each call's seconds) and, in brackets, timed in C (the solves alone)")
    print(f"{'arm':24s} {'all med':>8s} {'p99':>8s} {'LM med':>8s} {'all/LM':>7s} {'[all':>6s} {'LM':>5s}"
          f" {'all/LM]':>7s} {'found':>6s} {'LM in':>6s} {'ssik med':>9s} {'ssik/all':>8s} {'ikgeo med':>9s}"
          f" {'ikgeo/all':>9s} {'rtb med':>8s} {'rtb/all':>7s}   [us]")
    for r in rows:
        s, g, b = r.get("ssik", {}), r.get("ik_geo", {}), r.get("rtb", {})
        print(f"{r['arm']:24s} {r['all']['median_us']:8.1f} {r['all']['p99_us']:8.1f} {r['lm']['median_us']:8.1f} "
              f"{r['ratio_all_to_lm_median']:7.2f} {r['c']['all']['median_us']:6.1f} {r['c']['lm']['median_us']:5.1f} "
              f"{r['c']['ratio_all_to_lm_median']:7.2f} {r['generating_found']:6.3f} {r['lm_solution_found']:6.3f} "
              f"{s.get('median_us', float('nan')):9.1f} {s.get('ratio_to_ours_median', float('nan')):8.1f} "
              f"{g.get('median_us', float('nan')):9.1f} {g.get('ratio_to_ours_median', float('nan')):9.1f} "
              f"{b.get('median_us', float('nan')):8.1f} {b.get('ratio_to_ours_median', float('nan')):7.1f}")
        for peer in ("ssik", "ik_geo", "rtb"):
            if peer in r:
                print(f"    {peer}: " + ", ".join(f"{k}={v}" for k, v in r[peer].items()
                                                  if k not in ("median_us", "p99_us")))
        print(f"    real-solution counts 0..16: {r['counts']}")
        c = r["c"]
        same = lambda ok: "the same" if ok else "DIFFERENT"
        print(f"    real roots certified directly on {r['certified_share']:.1%} of splits; in C, ours against every "
              f"root by Aberth {c['ratio_all_to_every_root_median']:.2f} x (counts {same(c['every_root_same_counts'])}),"
              f" against the previous route (every root, angle kernels: {c['previous']['median_us']:.1f} us = "
              f"{c['ratio_previous_to_lm_median']:.2f} x LM) {c['ratio_all_to_previous_median']:.2f} x (counts "
              f"{same(c['previous_same_counts'])})")
        d, g = r["hard"]["tool_down"], r["hard"]["singular"]
        print(f"    tool pointing down: {d['flagged']}/{d['poses']} flagged, median {d['median_us']:.1f} us = "
              f"{d['ratio_to_random_median']:.2f} x a random pose's; at det J = 0: {g['flagged']}/{g['poses']} "
              f"flagged ({g['degenerate']} degenerate), {g['pairs_within_2e-4']} pairs of solutions within 2e-4, "
              f"the configuration among the solutions on {g['found']}/{g['poses'] - g['degenerate']} not degenerate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
