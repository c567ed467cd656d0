"""Hostile calls of every runtime C entry point under AddressSanitizer and UndefinedBehaviorSanitizer
(tests/c/hostile.c), and short libFuzzer runs of a generated function, the IK solve and the VGT tracking step
(tests/c/fuzz_*.c; `make fuzz` runs them longer).

Each case of the harness runs in its own process with a timeout: a crash, a sanitizer report, a hang or a
status other than the documented one fails that case alone."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from c_objects import SANITIZE, SANITIZED, compiled

ROOT = Path(__file__).resolve().parent.parent
C = ROOT / "runtime" / "c"
GEN = ROOT / "generated"
MODELS = ["toz2017_offset_wrist", "xu2001_triple_octahedron", "disc_pinching"]
FUZZ_MODELS = MODELS[:2]   # the fuzz targets call no pinching model (its clang build would be 3 s of nothing)
TIMEOUT = 30   # seconds per case; a hang fails the case (every case takes well under a second)
FUZZ_SECONDS = int(os.environ.get("MECHGEN_FUZZ_SECONDS", "5"))
FUZZ_TARGETS = ["fuzz_generated", "fuzz_ik", "fuzz_vgt_track"]


def _cc():
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def _sources(models):
    return sorted(C.glob("*.c")) + [GEN / m / f"{m}.c" for m in models]


def _includes(models):
    return [f"-I{C}"] + [f"-I{GEN / m}" for m in models]


def _build(cc, out: Path, main: Path, flags, models=MODELS):
    """Every source at -O0 under the sanitizers (tests/c_objects.py: compiled once per content, shared with the
    other sanitizer tests), linked with ``main``. libFuzzer's driver (its main) is linked once, with the harness:
    the sources are compiled fuzzer-no-link."""
    objects = [compiled(cc, src, [f.replace("-fsanitize=fuzzer,", "-fsanitize=fuzzer-no-link,") for f in flags])
               for src in _sources(models)]
    cmd = [cc, *flags, *_includes(models), str(main), *map(str, objects), "-o", str(out), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        pytest.fail(f"build failed: {' '.join(cmd)}\n{res.stderr[-4000:]}")
    return out


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    cc = _cc()
    if not cc:
        pytest.skip("no C compiler")
    tmp = tmp_path_factory.mktemp("hostile")
    probe = subprocess.run([cc, *SANITIZE, "-x", "c", "-", "-o", str(tmp / "probe")], input="int main(void){return 0;}",
                           capture_output=True, text=True)
    if probe.returncode or subprocess.run([str(tmp / "probe")]).returncode:
        pytest.skip(f"{cc} has no working AddressSanitizer/UndefinedBehaviorSanitizer")
    return _build(cc, tmp / "hostile", ROOT / "tests" / "c" / "hostile.c", SANITIZED)


def _pinching_args():
    meta = json.loads((GEN / "disc_pinching" / "disc_pinching.json").read_text())["metadata"]
    sim = meta["simulation"]
    return [str(len(meta["q0"])), str(meta["finger_dofs"][0]), repr(sim["alpha"]), repr(sim["beta"]),
            *map(repr, meta["q0"]), *map(repr, meta["s0"]), *[str(int(a)) for a in meta["adjust"]]]


def _cases():
    src = (ROOT / "tests" / "c" / "hostile.c").read_text()
    table = src[src.index("static const test_case cases[]"):]
    return [line.split('"')[1] for line in table.splitlines() if line.strip().startswith('{"')]


@pytest.mark.parametrize("case", _cases())
def test_hostile_case(harness, case):
    args = _pinching_args() if case.startswith("pinching_") else []
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=0:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")
    try:
        res = subprocess.run([str(harness), case, *args], capture_output=True, text=True, timeout=TIMEOUT, env=env)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case}: no answer within {TIMEOUT} s (a loop without a bound)")
    assert res.returncode == 0 and f"ok {case}" in res.stdout, (res.stdout[-3000:] + res.stderr[-3000:])


def test_case_list_matches_the_harness(harness):
    listed = subprocess.run([str(harness), "--list"], capture_output=True, text=True, check=True).stdout.split()
    assert listed == _cases() and len(listed) >= 20


# ---- libFuzzer ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def clang(tmp_path_factory):
    cc = shutil.which("clang")
    if not cc:
        pytest.skip("clang is not installed: the libFuzzer targets need it (apt-get install clang)")
    tmp = tmp_path_factory.mktemp("fuzzprobe")
    probe = subprocess.run([cc, "-fsanitize=fuzzer", "-x", "c", "-", "-o", str(tmp / "probe")],
                           input="#include <stdint.h>\n#include <stddef.h>\n"
                                 "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n){(void)d;(void)n;return 0;}",
                           capture_output=True, text=True)
    if probe.returncode:
        pytest.skip(f"clang has no libFuzzer runtime: {probe.stderr.strip()[:200]}")
    return cc


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("target", FUZZ_TARGETS)
def test_fuzz_briefly(clang, target, fuzz_dir, tmp_path):
    exe = _build(clang, fuzz_dir / target, ROOT / "tests" / "c" / f"{target}.c",
                 ["-std=c99", "-O0", "-g", "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all"], FUZZ_MODELS)
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=0")
    res = subprocess.run([str(exe), f"-max_total_time={FUZZ_SECONDS}", "-timeout=10", "-rss_limit_mb=1024",
                          "-seed=1", str(corpus)], capture_output=True, text=True, env=env,
                         timeout=FUZZ_SECONDS + 120)
    assert res.returncode == 0, res.stderr[-4000:]
    assert "Done" in res.stderr
