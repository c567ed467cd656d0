"""`mechgen export`: the exported package builds (plain cc, make, CMake; gcc, clang, g++) under strict flags, its
example controller runs, the float package has no double arithmetic on a Cortex-M4F and fits its text budget,
and float FK agrees with double."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_cli as mechgen
from runtime.export import export

MODEL = "toz2017_offset_wrist"
STRICT = ["-Wall", "-Wextra", "-Werror", "-Wconversion", "-Wdouble-promotion", "-Wshadow", "-Wcast-qual"]
ARM = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
TEXT_BUDGET = 64 * 1024   # the whole float export of the Toz arm on a Cortex-M4F at -Os
# -Os (MG_SERIAL_IK_UNROLL off) keeps the builds quick; one build below uses -O2 with the unrolled kernels
OPT = "-Os"


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    out = {}
    for precision in ("double", "float"):
        d = tmp_path_factory.mktemp(precision)
        export(MODEL, d, precision)
        out[precision] = d
    return out


def _sources(d: Path, example=True):
    return sorted(str(p) for p in d.glob("*.c") if example or p.name != "example.c")


def _run(cmd, **kw):
    res = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))}\n{res.stdout[-2000:]}{res.stderr[-4000:]}"
    return res


def test_cli_writes_the_package(tmp_path):
    res = mechgen("export", MODEL, "--out", tmp_path / "pkg", "--precision", "float")
    assert res.returncode == 0, res.stderr
    names = {p.name for p in (tmp_path / "pkg").iterdir()}
    assert {f"{MODEL}.c", f"{MODEL}.h", f"{MODEL}_robot.h", "serial_ik.c", "rng.c", "CMakeLists.txt", "Makefile",
            f"{MODEL}.pc.in", "example.c", "README.md"} <= names
    assert "alo.c" not in names and "linalg.c" not in names          # only the solvers the IK needs
    bad = mechgen("export", "xu2001_triple_octahedron", "--out", tmp_path / "v", "--precision", "float")
    assert bad.returncode == 2 and "single precision is not available for kind 'vgt'" in bad.stderr


def test_float_export_needs_neither_sympy_nor_derive(tmp_path):
    """The float pair is committed in generated/ (<model>_float.c/.h): a firmware engineer exports it with the
    runtime alone; the package's .c includes the package's header name."""
    code = ("import sys; sys.modules['sympy'] = None; sys.modules['derive'] = None\n"
            "from runtime.export import export\n"
            f"export({MODEL!r}, {str(tmp_path)!r}, 'float')\n")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    c = (tmp_path / f"{MODEL}.c").read_text()
    assert f'#include "{MODEL}.h"' in c and "_float.h" not in c and "sinf(" in c
    assert (tmp_path / f"{MODEL}.c").read_text() == (ROOT / "generated" / MODEL / f"{MODEL}_float.c").read_text() \
        .replace(f'#include "{MODEL}_float.h"', f'#include "{MODEL}.h"')


def test_headers_have_extern_c_and_no_cffi_markers(packages):
    for d in packages.values():
        for h in d.glob("*.h"):
            text = h.read_text()
            assert "cdef-begin" not in text and "cdef-end" not in text, h.name
            # headers that declare functions (serial_ik_kernels.h defines serial_ik.c's static kernels)
            if "(" in text and h.name not in ("mg_real.h", "serial_ik_kernels.h"):
                assert 'extern "C"' in text, h.name


def test_robot_constants_are_exact(packages):
    from runtime.loader import load
    meta = load(MODEL).manifest["metadata"]
    text = (packages["double"] / f"{MODEL}_robot.h").read_text()
    P = MODEL.upper()
    assert f"#define {P}_NQ {meta['n_joints']}" in text
    lower = re.search(rf"#define {P}_LOWER_INIT \{{(.*?)\}}", text).group(1).split(", ")
    assert [float(x) for x in lower] == [lim[0] for lim in meta["limits"]]   # round-trips exactly
    ftext = (packages["float"] / f"{MODEL}_robot.h").read_text()
    flower = re.search(rf"#define {P}_LOWER_INIT \{{(.*?)\}}", ftext).group(1).split(", ")
    assert all(x.endswith("f") for x in flower)
    assert np.float32(float(flower[0][:-1])) == np.float32(meta["limits"][0][0])


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("compiler", ["gcc", "clang"])
def test_plain_build_strict_and_example_runs(packages, precision, compiler, tmp_path):
    cc = shutil.which(compiler)
    if not cc:
        pytest.skip(f"{compiler} is not installed")
    exe = tmp_path / "example"
    opt = "-O2" if (compiler, precision) == ("gcc", "double") else OPT
    _run([cc, "-std=c99", opt, "-pedantic", *STRICT, *_sources(packages[precision]), "-lm", "-o", str(exe)])
    res = _run([str(exe)])
    assert "0 failures" in res.stdout and f"({precision})" in res.stdout


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["double", "float"])
def test_cxx_controller_links_the_c_library(packages, precision, tmp_path):
    gxx, gcc = shutil.which("g++"), shutil.which("gcc")
    if not gxx or not gcc:
        pytest.skip("g++ or gcc is not installed")
    d = packages[precision]
    objs = []
    for src in _sources(d, example=False):
        o = tmp_path / (Path(src).stem + ".o")
        _run([gcc, "-std=c99", OPT, "-pedantic", *STRICT, "-c", src, "-o", str(o)])
        objs.append(str(o))
    _run([gxx, "-std=c++11", OPT, *STRICT, "-x", "c++", "-c", str(d / "example.c"), "-o", str(tmp_path / "ex.o")])
    _run([gxx, str(tmp_path / "ex.o"), *objs, "-lm", "-o", str(tmp_path / "ex")])
    assert "0 failures" in _run([str(tmp_path / "ex")]).stdout
    # and the whole package compiles as C++ too
    _run([gxx, "-std=c++11", OPT, *STRICT, "-x", "c++", *_sources(d), "-lm", "-o", str(tmp_path / "ex_cxx")])


@pytest.mark.slow
def test_make_and_cmake_builds_install_a_package(packages, tmp_path):
    d = packages["float"]
    if shutil.which("make"):
        work = tmp_path / "make"
        shutil.copytree(d, work)
        _run(["make", "-C", str(work), "CFLAGS=-std=c99 -Os -Wall -Wextra -Werror"])
        assert "0 failures" in _run([str(work / f"{MODEL}_example")]).stdout
        _run(["make", "-C", str(work), "install", f"PREFIX={tmp_path / 'prefix_make'}"])
        assert (tmp_path / "prefix_make" / "lib" / "pkgconfig" / f"{MODEL}.pc").exists()
    cmake = shutil.which("cmake")
    if not cmake:
        pytest.skip("cmake is not installed (apt-get install cmake)")
    build, prefix = tmp_path / "build", tmp_path / "prefix"
    _run([cmake, "-S", str(d), "-B", str(build), f"-DCMAKE_INSTALL_PREFIX={prefix}", "-DCMAKE_BUILD_TYPE=MinSizeRel"])
    _run([cmake, "--build", str(build)])
    assert "0 failures" in _run([str(build / f"{MODEL}_example")]).stdout
    _run([cmake, "--install", str(build)])
    pc = next(prefix.rglob(f"{MODEL}.pc")).read_text()
    assert str(prefix) in pc and f"-l{MODEL}" in pc
    assert next(prefix.rglob(f"{MODEL}Config.cmake"))
    # a consumer project finds it with find_package
    user = tmp_path / "user"
    user.mkdir()
    shutil.copy(d / "example.c", user / "main.c")
    (user / "CMakeLists.txt").write_text(f"cmake_minimum_required(VERSION 3.13)\nproject(user C)\n"
                                         f"find_package({MODEL} REQUIRED)\nadd_executable(user main.c)\n"
                                         f"target_link_libraries(user PRIVATE {MODEL}::{MODEL})\n")
    _run([cmake, "-S", str(user), "-B", str(user / "b"), f"-DCMAKE_PREFIX_PATH={prefix}"])
    _run([cmake, "--build", str(user / "b")])
    assert "0 failures" in _run([str(user / "b" / "user")]).stdout


def test_float_package_on_cortex_m4f(packages, tmp_path):
    cc = shutil.which("arm-none-eabi-gcc")
    if not cc:
        pytest.skip("arm-none-eabi-gcc is not installed (apt-get install gcc-arm-none-eabi)")
    d = packages["float"]
    objs = []
    for src in _sources(d, example=False):
        o = tmp_path / (Path(src).stem + ".o")
        _run([cc, "-std=c99", "-Os", "-pedantic", *STRICT, *ARM, "-ffunction-sections", "-fstack-usage", "-c", src,
              "-o", str(o)], cwd=tmp_path)
        objs.append(str(o))
    nm = _run(["arm-none-eabi-nm", *objs]).stdout
    assert "__aeabi_d" not in nm, [line for line in nm.splitlines() if "__aeabi_d" in line]
    size = _run(["arm-none-eabi-size", "-t", *objs]).stdout
    text = int(size.strip().splitlines()[-1].split()[0])
    stack = sorted((int(line.split("\t")[1]), line.split("\t")[0].rsplit(":", 1)[-1])
                   for su in tmp_path.glob("*.su") for line in su.read_text().splitlines())[::-1]
    print(f"\nCortex-M4F -Os float export of {MODEL}: text {text} bytes; largest frames {stack[:4]}")
    assert text < TEXT_BUDGET


def test_float_fk_agrees_with_double(packages, tmp_path):
    """Float FK within 1e-5 relative of double over random configurations (C, both packages)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    rng = np.random.default_rng(3)
    qs = rng.uniform(-np.pi, np.pi, size=(200, 6))
    (tmp_path / "q.txt").write_text("\n".join(" ".join(repr(float(x)) for x in q) for q in qs) + "\n")
    results = {}
    for precision, d in packages.items():
        main = tmp_path / f"fk_{precision}.c"
        main.write_text(f'#include <stdio.h>\n#include "{MODEL}.h"\nint main(void){{ double v[6]; mg_t q[6], T[16];'
                        f' int j; while (scanf("%lf %lf %lf %lf %lf %lf", v, v+1, v+2, v+3, v+4, v+5) == 6) {{'
                        f' for (j = 0; j < 6; ++j) q[j] = (mg_t)v[j]; if ({MODEL}_fk_pose(q, T)) return 1;'
                        f' for (j = 0; j < 16; ++j) printf("%.17g ", (double)T[j]); printf("\\n"); }} return 0; }}\n'
                        .replace("mg_t", "float" if precision == "float" else "double"))
        exe = tmp_path / f"fk_{precision}"
        _run([cc, "-std=c99", OPT, f"-I{d}", str(main), str(d / f"{MODEL}.c"), "-lm", "-o", str(exe)])
        out = _run([str(exe)], input=(tmp_path / "q.txt").read_text()).stdout
        results[precision] = np.array([[float(x) for x in line.split()] for line in out.splitlines()])
    Td, Tf = results["double"], results["float"]
    scale = np.max(np.abs(Td[:, [3, 7, 11]]))
    pos_rel = np.max(np.abs(Tf[:, [3, 7, 11]] - Td[:, [3, 7, 11]])) / scale
    rot = np.max(np.abs(Tf[:, [0, 1, 2, 4, 5, 6, 8, 9, 10]] - Td[:, [0, 1, 2, 4, 5, 6, 8, 9, 10]]))
    print(f"\nfloat vs double FK over 200 configurations: position {pos_rel:.2e} relative to the reach, "
          f"rotation entries {rot:.2e}")
    assert pos_rel < 1e-5 and rot < 1e-5
