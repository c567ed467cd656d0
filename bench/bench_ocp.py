"""IPOPT on the Toz arm's via-point OCP (runtime/ocp/serial.py), two ways, in one run:

* generated: the model's generated CasADi SX functions (inverse_dynamics, fk_position); CasADi differentiates
  them, IPOPT gets exact first and second derivatives;
* lambdified: what a user without the pipeline would do: the same SymPy expressions turned into NumPy functions
  by ``sympy.lambdify``, wrapped as ``casadi.Callback`` with CasADi's finite differences for the Jacobians (per
  instance, the same assembly as the generated route: runtime/ocp/sparse_nlp.py) and IPOPT's limited-memory
  (L-BFGS) Hessian (finite-difference Hessians of a 1500-variable NLP are not usable).

Same transcription, same initial guess, same tolerances.  Prints IPOPT seconds (building the derivative functions
included) and iterations of every route as it finishes, and the ratio of the finite-difference route to the
generated one with the exact Hessian, both in one process.  ``python bench/bench_ocp.py [--knots N] [--study NAME]``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import runtime  # noqa: E402
from derive.__main__ import derive_file  # noqa: E402
from runtime import loader  # noqa: E402
from runtime.ocp import serial, studies  # noqa: E402

MODEL = "toz2017_offset_wrist"


class NumpyFunction(ca.Callback):
    """A lambdified NumPy function as a CasADi function; derivatives by CasADi's finite differences."""

    def __init__(self, name, fn, sizes_in, size_out):
        ca.Callback.__init__(self)
        self.fn, self.sizes_in, self.size_out = fn, sizes_in, size_out
        self.construct(name, {"enable_fd": True, "fd_method": "central"})

    def get_n_in(self):
        return len(self.sizes_in)

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.sizes_in[i], 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.size_out, 1)

    def eval(self, args):
        vals = [np.array(a).ravel() for a in args]
        return [ca.DM(np.asarray(self.fn(*vals), float).reshape(self.size_out, 1))]


def lambdified(name):
    spec = derive_file(loader.resolve(name))
    out = []
    for fname in ("inverse_dynamics", "fk_position"):
        f = spec.function(fname)
        syms = [list(i.symbols) for i in f.inputs]
        expr = list(f.outputs[0].expr)
        raw = sp.lambdify(syms, expr, "numpy", cse=True)
        out.append(NumpyFunction(f"{fname}_np", raw, [len(s) for s in syms], len(expr)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--knots", type=int, default=None)
    ap.add_argument("--study", default=None)
    args = ap.parse_args(argv)
    m = runtime.load(MODEL)
    study = studies.pick(studies.declared(loader.resolve(MODEL), m.metadata), args.study, MODEL)
    rows = []

    def row(label, res):
        rows.append((label, res))
        if len(rows) == 1:
            print(f"{MODEL} / {study['name']}: IPOPT on the via-point OCP "
                  f"({res['kkt']['variables']} variables, {res['kkt']['constraints']} constraints)")
            print(f"{'route':<48} {'IPOPT s':>9} {'iter':>6} {'status':<28} {'objective':>10} {'resim ok':>8}")
        print(f"{label:<48} {res['seconds']:9.3f} {res['iterations']:6d} {res['status']:<28} "
              f"{res['objective']:10.5f} {str(res['resimulation']['success']):>8}", flush=True)

    row("generated SX, exact Hessian", serial.solve(m, study, args.knots))
    row("generated SX, L-BFGS Hessian",
        serial.solve(m, study, args.knots, ipopt={"hessian_approximation": "limited-memory"}))
    t0 = time.perf_counter()
    fns = lambdified(MODEL)
    setup = time.perf_counter() - t0
    r = serial.solve(m, study, args.knots, functions=fns, ipopt={"hessian_approximation": "limited-memory",
                                                                 "max_iter": 1000})
    row("lambdified NumPy + finite differences, L-BFGS", r)
    base = rows[0][1]["seconds"]
    print(f"lambdify set-up (SymPy derive + lambdify): {setup:.2f} s, not counted above")
    per_it = lambda res: res["seconds"] / max(1, res["iterations"])
    print(f"ratio lambdified+FD / generated exact (IPOPT seconds, same process): {rows[2][1]['seconds'] / base:.1f}x "
          f"(goal >= 10x); per iteration: {per_it(rows[2][1]) / per_it(rows[0][1]):.1f}x; "
          f"lambdified+FD / generated L-BFGS: {rows[2][1]['seconds'] / rows[1][1]['seconds']:.1f}x")


if __name__ == "__main__":
    main()
