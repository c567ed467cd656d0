"""Per-call cost of fk_pose and fk_pose + jacobian_geometric, for every serial model:

mechgen's generated C and CasADi's own generated C (same expressions, same compiler flags, one C timing
loop), the CasADi Function called from Python, and SymPy lambdify (NumPy).  Ratios are to mechgen's C.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from derive.kinds import module_for  # noqa: E402
from derive.model import load_model  # noqa: E402
import runtime  # noqa: E402
from runtime.build import CFLAGS  # noqa: E402

FLAGS = [f for f in CFLAGS if f not in ("-fPIC", "-shared")]


def per_call_python(fn, arg, number=2000):
    fn(arg)
    return min(timeit.repeat(lambda: fn(arg), number=number, repeat=3)) / number * 1e9


def bench_model(name: str, tmp: Path) -> dict:
    man = json.loads((ROOT / "generated" / name / f"{name}.json").read_text())
    n = man["metadata"]["n_joints"]
    m = runtime.load(name)
    fk, jac = m.casadi("fk_pose"), m.casadi("jacobian_geometric")
    q = ca.SX.sym("q", n)
    cg = ca.CodeGenerator("casadi_gen.c", {"with_header": False})
    cg.add(ca.Function("ca_fk_pose", [q], [fk(q)]))
    cg.add(ca.Function("ca_jacobian", [q], [jac(q)]))
    cg.generate(str(tmp) + "/")
    exe = tmp / f"timing_{name}"
    subprocess.run(["cc", *FLAGS, "-Wno-unused-parameter", f"-DNQ={n}", f"-DOURS_FK={name}_fk_pose",
                    f"-DOURS_J={name}_jacobian_geometric", f"-DOURS_FJ={name}_fk_pose_jacobian",
                    str(ROOT / "bench/c/fk_timing.c"),
                    str(ROOT / "generated" / name / f"{name}.c"), str(tmp / "casadi_gen.c"), "-o", str(exe),
                    "-lm"], check=True)
    out = subprocess.run([str(exe), "2000000"], capture_output=True, text=True, check=True).stdout
    ns = {k: float(v) for k, v in (line.split() for line in out.strip().splitlines())}

    qv = np.random.default_rng(0).uniform(-3, 3, n)
    ns["casadi_python_fk"] = per_call_python(fk, qv)
    ns["casadi_python_fk_jac"] = per_call_python(lambda x: (fk(x), jac(x)), qv)
    model = load_model(ROOT / man["source"], root=ROOT)
    spec = module_for(model).derive(model)
    syms = list(spec.function("fk_pose").inputs[0].symbols)
    lam_fk = sp.lambdify(syms, spec.function("fk_pose").outputs[0].expr, "numpy")
    lam_j = sp.lambdify(syms, spec.function("jacobian_geometric").outputs[0].expr, "numpy")
    ns["sympy_lambdify_fk"] = per_call_python(lambda x: lam_fk(*x), qv, 500)
    ns["sympy_lambdify_fk_jac"] = per_call_python(lambda x: (lam_fk(*x), lam_j(*x)), qv, 500)
    ops = {f["name"]: f["ops"] for f in man["functions"]}
    return {"model": name, "ns_per_call": ns,
            "ops": {k: ops[k] for k in ("fk_pose", "jacobian_geometric", "fk_pose_jacobian")}}


def main():
    models = sorted(p.parent.name for p in (ROOT / "generated").glob("*/*.json")
                    if json.loads(p.read_text())["kind"] == "serial")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in models:
            r = bench_model(name, Path(tmp))
            results.append(r)
            ns = r["ns_per_call"]
            print(f"{name}: CSE op count fk_pose {r['ops']['fk_pose']}, "
                  f"jacobian_geometric {r['ops']['jacobian_geometric']}")
            print(f"  {'implementation':<22}{'fk_pose ns':>12}{'ratio':>9}{'fk+jac ns':>12}{'ratio':>9}")
            for label, key in [("mechgen C", "mechgen"), ("CasADi codegen C", "casadi"),
                               ("CasADi from Python", "casadi_python"), ("SymPy lambdify", "sympy_lambdify")]:
                a, b = ns[f"{key}_fk"], ns[f"{key}_fk_jac"]
                print(f"  {label:<22}{a:>12.1f}{a / ns['mechgen_fk']:>9.2f}{b:>12.1f}"
                      f"{b / ns['mechgen_fk_jac']:>9.2f}")
            b = ns["mechgen_fused_fk_jac"]
            print(f"  {'mechgen C, fused':<22}{'':>12}{'':>9}{b:>12.1f}{b / ns['mechgen_fk_jac']:>9.2f}"
                  f"   (fk_pose_jacobian, {r['ops']['fk_pose_jacobian']} ops)")
    if "--json" in sys.argv:
        print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
