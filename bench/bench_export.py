"""Exported C package of the Toz arm: per-call time of the float and double builds here, and code size per
function and per configuration (x86-64 -O2/-Os, unrolling on/off; Cortex-M4F -Os when arm-none-eabi-gcc is
installed). Times are printed with the double build as the baseline of the same run.

    .venv/bin/python bench/bench_export.py
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from runtime.export import export  # noqa: E402

MODEL = "toz2017_offset_wrist"
ARM = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]

TIMING = r"""
#include <stdio.h>
#include <time.h>
#include "@M@.h"
#include "@M@_robot.h"
static double now(void) { struct timespec t; timespec_get(&t, TIME_UTC); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(void)
{
    mg_serial_ik_robot robot; mg_serial_ik_options o; mg_serial_ik_result r;
    mg_real q[6], qs[6], T[16], sink = MG_R(0.0);
    int k, j, n = 20000, ok = 0; double t0, t_fk, t_ik;
    @M@_robot_init(&robot); mg_serial_ik_default_options(&o); o.max_restarts = 2;
    t0 = now();
    for (k = 0; k < n; ++k) { for (j = 0; j < 6; ++j) q[j] = MG_R(0.001) * (mg_real)(k % 1000) + (mg_real)j * MG_R(0.1);
        @M@_fk_pose(q, T); sink += T[3]; }
    t_fk = (now() - t0) / n;
    t0 = now();
    for (k = 0; k < n / 10; ++k) { for (j = 0; j < 6; ++j) q[j] = MG_R(0.3) * MG_SIN(MG_R(0.01) * (mg_real)k + (mg_real)j);
        @M@_fk_pose(q, T); for (j = 0; j < 6; ++j) qs[j] = q[j] + MG_R(0.01);
        ok += mg_serial_ik_solve(&robot, &o, 6, T, qs, qs, &r) == MG_OK; }
    t_ik = (now() - t0) / (n / 10);
    printf("%.6g %.6g %d %g\n", t_fk * 1e6, t_ik * 1e6, ok, (double)sink);
    return 0;
}
"""


def _run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, check=True, **kw).stdout


def _sizes(cc, nm, d: Path, flags, tmp: Path, tag: str):
    """{function: bytes} of the library (text), from nm --size-sort."""
    objs = []
    for src in sorted(p for p in d.glob("*.c") if p.name != "example.c"):
        o = tmp / f"{tag}_{src.stem}.o"
        _run([cc, "-std=c99", *flags, "-c", str(src), "-o", str(o)])
        objs.append(str(o))
    out = {}
    for line in _run([nm, "--size-sort", "-S", *objs]).splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tT":
            out[parts[3]] = out.get(parts[3], 0) + int(parts[1], 16)
    return out


def main():
    tmp = Path(tempfile.mkdtemp(prefix="mechgen_bench_export_"))
    pk = {p: tmp / p for p in ("double", "float")}
    for p, d in pk.items():
        export(MODEL, d, p)
    cc = shutil.which("gcc") or "cc"
    print(f"== per-call time, {MODEL}, x86-64 gcc -O2 (microseconds; pose IK seeded 0.01 rad away, max_restarts 2)")
    base = None
    for p, d in pk.items():
        (d / "timing.c").write_text(TIMING.replace("@M@", MODEL))
        exe = tmp / f"timing_{p}"
        srcs = [str(s) for s in d.glob("*.c") if s.name != "example.c"]
        _run([cc, "-std=c11", "-O2", *srcs, "-lm", "-o", str(exe)])   # timespec_get: C11
        fk, ik, ok, _ = _run([str(exe)]).split()
        fk, ik = float(fk), float(ik)
        base = base or (fk, ik)
        print(f"{p:>7}: fk_pose {fk:7.3f} us ({fk / base[0]:.2f}x)   IK {ik:7.2f} us ({ik / base[1]:.2f}x)   "
              f"converged {ok}/2000")
        (d / "timing.c").unlink()
    print("\n== library text per configuration (bytes)")
    configs = [("x86-64 -O2", cc, "nm", ["-O2"]), ("x86-64 -O2, MG_SERIAL_IK_UNROLL=0", cc, "nm",
                                                   ["-O2", "-DMG_SERIAL_IK_UNROLL=0"]),
               ("x86-64 -Os", cc, "nm", ["-Os"])]
    if shutil.which("arm-none-eabi-gcc"):
        configs += [("Cortex-M4F -Os", "arm-none-eabi-gcc", "arm-none-eabi-nm", ["-Os", *ARM]),
                    ("Cortex-M4F -O2", "arm-none-eabi-gcc", "arm-none-eabi-nm", ["-O2", *ARM])]
    else:
        print("(arm-none-eabi-gcc is not installed: the Cortex-M4F rows are left out)")
    table = {}
    for name, c, nm, flags in configs:
        for p, d in pk.items():
            table[(name, p)] = _sizes(c, nm, d, flags, tmp, f"{p}_{len(table)}")
    for (name, p), sizes in table.items():
        print(f"{name:>36} {p:>6}: total {sum(sizes.values()):7d}")
    print("\n== text per function, Cortex-M4F -Os float" if ("Cortex-M4F -Os", "float") in table
          else "\n== text per function, x86-64 -Os float")
    sizes = table.get(("Cortex-M4F -Os", "float")) or table[("x86-64 -Os", "float")]
    for fn, size in sorted(sizes.items(), key=lambda kv: -kv[1])[:15]:
        print(f"{size:7d}  {fn}")
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
