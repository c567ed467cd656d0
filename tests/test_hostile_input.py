"""Hostile and broken input: no code runs from a model file, no traceback, no hang, one located line, exit 2.

Each model case is the Toz arm's (or the pinching model's) file with one line changed, as a user sharing a file
could do. Every refusal must be one line naming the file and the line, before any derivation starts, and quickly.
"""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, run_cli, run_cli_process

TOZ = (ROOT / "models/toz2017_offset_wrist.toml").read_text()
PINCH = (ROOT / "models/yoshida2010_pinching.toml").read_text()
# the smallest arm of the test zoo, where a test must derive a new file (a derivation of it takes seconds)
PLANAR = ROOT / "tests/models/ik_test_planar2.toml"
TITLE = 'title = "6-DOF NN-type serial arm with offset wrist (Toz 2017)"'
D1 = 'd = "l1"'
assert TITLE in TOZ and D1 in TOZ


def _variant(tmp_path: Path, text: str, name: str = "hostile.toml") -> Path:
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


# (case, old text of the Toz file, new text, what the message must mention)
MODEL_CASES = [
    ("alpha_1e400", 'alpha = "-pi/2"', 'alpha = "1e400"', "finite"),
    ("d_overflow", D1, 'd = "1e308*10"', "finite"),
    ("d_div_zero", D1, 'd = "1/0"', "division by zero"),
    ("d_log0", D1, 'd = "log(0)"', "finite"),
    ("d_sqrt_minus1", D1, 'd = "sqrt(-1)"', "real"),
    ("d_exp1000", D1, 'd = "exp(1000)"', "finite"),
    ("sin_no_args", D1, 'd = "sin()"', "takes 1 argument"),
    ("atan2_one_arg", D1, 'd = "atan2(1)"', "takes 2 arguments"),
    ("huge_power", D1, 'd = "2**10000000"', "exponent"),
    ("tower_power", D1, 'd = "9**9**9"', "exponent"),
    ("digits_5000", D1, 'd = "' + "9" * 5000 + '"', "longer than"),
    ("int_literal", D1, 'd = ' + "9" * 5000, "digits"),
    ("int_literal_400", D1, 'd = ' + "9" * 400, "finite"),
    ("sum_3000", D1, 'd = "' + "+".join(["1"] * 3000) + '"', "longer than"),
    ("unary_100000", D1, 'd = "' + "-" * 100000 + '1"', "longer than"),
    ("nested_parens", D1, 'd = "' + "(" * 300 + "1" + ")" * 300 + '"', "nested"),
    ("many_nodes", D1, 'd = "' + "+".join(["(1+1+1+1)"] * 60) + '"', "more than"),
    ("deep_sum", D1, 'd = "' + "+".join(["1"] * 450) + '"', "nested deeper"),
    ("attribute", D1, 'd = "l1.__class__"', "not allowed"),
    ("call_dunder", D1, 'd = "__import__(\'os\')"', "unknown function"),
    ("lambda", D1, 'd = "(lambda: 1)()"', "not allowed"),
    ("unicode_digits", D1, 'd = "\u0661\u0662"', "ASCII"),
    ("pi_shadowed", "[parameters]          # Table 2, structural parameters [cm]\n",
     "[parameters]\npi = 3\n", "not a constant or function"),
    ("sin_shadowed", "[parameters]          # Table 2, structural parameters [cm]\n",
     "[parameters]\nsin = 3\n", "not a constant or function"),
    ("name_300", 'name = "toz2017_offset_wrist"', 'name = "' + "a" * 300 + '"', "C identifier"),
    ("name_newline", 'name = "toz2017_offset_wrist"', 'name = "toz2017_offset_wrist\\n"', "C identifier"),
    ("name_injection", 'name = "toz2017_offset_wrist"', 'name = "x; system(1)"', "C identifier"),
    ("unit_comment", 'length = "cm"', 'length = "cm */ int pwn; /*"', "length unit"),
    ("unit_unknown", 'length = "cm"', 'length = "furlong"', "length unit"),
    ("title_newline", TITLE, 'title = "two\\nlines"', "one line"),
    ("title_huge", TITLE, 'title = "' + "x" * 5000 + '"', "one line"),
    ("unknown_table", "[alo]", "[targetz]\nx = 1\n[alo]", "known keys"),
    ("limits_degrees", 'limits = ["-pi", "pi"]', "limits = [-160, 160]", "degrees"),
    ("ants_huge", "ants = 40", "ants = 9223372036854775807", "<="),
]


def _apply(old: str, new: str, base: str = TOZ) -> str:
    assert old in base, old
    return base.replace(old, new, 1)


@pytest.mark.parametrize("case, old, new, message", MODEL_CASES, ids=[c[0] for c in MODEL_CASES])
def test_malformed_model_one_located_line(tmp_path, case, old, new, message):
    f = _variant(tmp_path, _apply(old, new))
    res = run_cli("fk", f, "--q", "0,0,0,0,0,0")
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if not ln.startswith(("deriving ", "generated ", "compiling "))]
    assert len(lines) == 1, res.stderr
    assert re.search(r"hostile\.toml(:\d+)?: ", lines[0]), lines[0]
    assert message.lower() in lines[0].lower(), lines[0]


def test_too_many_joints(tmp_path):
    i = TOZ.index("[[serial.joints]]")
    j = TOZ.index("[[targets]]")
    joint = TOZ[i:TOZ.index("[[serial.joints]]", i + 1)]
    text = TOZ[:i] + joint * 17 + TOZ[j:]
    res = run_cli("fk", _variant(tmp_path, text), "--q", ",".join(["0"] * 17))
    assert res.returncode == 2 and "at most 16 joints" in res.stderr and len(res.stderr.splitlines()) == 1


def test_non_utf8_and_not_toml(tmp_path):
    res = run_cli("fk", _variant(tmp_path, TOZ.encode().replace(b"Toz 2017)", b"Toz \xff2017)")), "--q", "0")
    assert res.returncode == 2 and "UTF-8" in res.stderr and "hostile.toml:" in res.stderr
    res = run_cli("fk", _variant(tmp_path, "kind = [[[[[", "x.toml"), "--q", "0")
    assert res.returncode == 2 and "valid TOML" in res.stderr and len(res.stderr.splitlines()) == 1


def test_pinching_model_bounds(tmp_path):
    res = run_cli("pinching", _variant(tmp_path, _apply("duration = 5.0", "duration = 1e308", PINCH)))
    assert res.returncode == 2 and "duration" in res.stderr and "hostile.toml:" in res.stderr
    # a 50-link finger is refused before anything is derived (the C runtime holds 16 coordinates)
    links = "links = [{ length = 0.065, mass = 0.045 }, { length = 0.039, mass = 0.025 }, { length = 0.026, mass = 0.015 }]"
    fifty = "links = [" + ", ".join(["{ length = 0.01, mass = 0.01 }"] * 50) + "]"
    text = _apply(links, fifty, PINCH)
    res = run_cli("pinching", _variant(tmp_path, text, "fifty.toml"))
    assert res.returncode == 2 and "at most" in res.stderr and "links" in res.stderr, res.stderr


def test_model_text_never_becomes_code(tmp_path):
    """A title that closes the Python docstring and the C comment, and a note-worthy name: nothing runs."""
    marker = tmp_path / "PWNED"
    py = f'\\"\\"\\" + str(__import__(\'pathlib\').Path(\'{marker}\').write_text(\'py\')) + \\"\\"\\"'
    c = (f'*/ __attribute__((constructor)) static void pwn(void) {{ FILE *f = fopen(\\"{marker}\\", \\"w\\"); }}'
         ' /* #error x \\\\')
    text = _apply('title = "IK test arm: planar 2R"', f'title = "{py} {c}"', PLANAR.read_text())
    f = _variant(tmp_path, text.replace('name = "ik_test_planar2"', 'name = "hostile_title"'))
    res = run_cli("fk", f, "--q", "0.1,0.2", "--json")
    assert res.returncode == 0, res.stderr
    import runtime
    m = runtime.load(f)
    m.casadi_module()                      # the generated Python, imported as a user would
    m.casadi("fk_pose")
    header = (m.directory / "hostile_title.h").read_text()
    comment_end = header.index("*/")       # the first comment closes only after the whole preamble
    assert "#ifndef MECHGEN_HOSTILE_TITLE_H" in header[comment_end:] and "pwn" in header[:comment_end]
    exe = tmp_path / "probe"
    main = tmp_path / "main.c"
    main.write_text('#include <stdio.h>\n#include "hostile_title.h"\nint main(void) { double q[2] = {0}, T[16];'
                    ' return hostile_title_fk_pose(q, T); }\n')
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{m.directory}", str(main),
                    str(m.directory / "hostile_title.c"), "-o", str(exe), "-lm"], check=True)
    subprocess.run([str(exe)], check=True)
    assert not marker.exists(), marker.read_text()


CLI_CASES = [
    ("empty_pose", ["vgt", "xu2001_triple_octahedron", "--pose", ""], "nothing"),
    ("underscore", ["fk", "toz2017_offset_wrist", "--q", "1_0,0,0,0,0,0"], "decimal"),
    ("arabic_digits", ["fk", "toz2017_offset_wrist", "--q", "\u0661,0,0,0,0,0"], "decimal"),
    ("inf", ["fk", "toz2017_offset_wrist", "--q", "inf,0,0,0,0,0"], "decimal"),
    ("nan", ["fk", "toz2017_offset_wrist", "--q", "nan,0,0,0,0,0"], "decimal"),
    ("target_name", ["fk", "P1", "--q", "0"], "no model named"),
    ("huge_position", ["ik", "toz2017_offset_wrist", "--position", "1e308,0,0", "--json"], "number in"),
    ("huge_pose", ["ik", "toz2017_offset_wrist", "--pose", "1,0,0,1e308,0,1,0,0,0,0,1,0,0,0,0,1"], "number in"),
    ("ants_1e9", ["ik", "toz2017_offset_wrist", "--position", "1,2,3", "--method", "alo", "--ants", "1000000000"],
     "--ants"),
    ("ants_2_31", ["alo-table", "toz2017_offset_wrist", "--ants", "2147483648"], "--ants"),
    ("iterations_1e8", ["ik", "toz2017_offset_wrist", "--position", "1,2,3", "--method", "alo",
                        "--iterations", "100000000"], "--iterations"),
    ("negative_runs", ["alo-table", "toz2017_offset_wrist", "--runs", "-1"], "--runs"),
    ("out_is_file", ["vgt", "xu2001_triple_octahedron", "--out", "/etc/passwd"], "not a folder"),
    ("duration_huge", ["pinching", "yoshida2010_pinching", "--duration", "1e308"], "--duration"),
    ("tol_zero", ["ik", "toz2017_offset_wrist", "--position", "1,2,3", "--tol", "0"], "--tol"),
    ("unknown_option", ["fk", "toz2017_offset_wrist", "--q", "0,0,0,0,0,0", "--frobnicate"], "unrecognized"),
]


@pytest.mark.parametrize("case, argv, message", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_malformed_cli_input_one_line(case, argv, message):
    res = run_cli(*argv)
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.strip().splitlines() if not ln.startswith(("deriving ", "generated ", "compiling "))]
    assert len(lines) == 1 and message in lines[0], res.stderr


def test_plot_paths(tmp_path):
    res = run_cli("fk", "toz2017_offset_wrist", "--q", "0,0,0,0,0,0", "--plot", tmp_path)
    assert res.returncode == 2 and "is a folder" in res.stderr and not (tmp_path.parent / f"{tmp_path.name}.png").exists()
    res = run_cli("fk", "toz2017_offset_wrist", "--q", "0,0,0,0,0,0", "--plot", tmp_path / "missing/dir/x.png")
    assert res.returncode == 2 and "does not exist" in res.stderr and not (tmp_path / "missing").exists()


def test_non_finite_result_is_a_status_not_json_nan(tmp_path):
    """A computed non-finite number is printed as null with a status, exit 1 (never NaN/Infinity in JSON)."""
    from runtime.cli import StudyFailed, emit_json
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(StudyFailed):
        emit_json({"x": float("inf"), "y": [1.0, float("nan")]})
    out = json.loads(buf.getvalue())
    assert out["x"] is None and out["y"] == [1.0, None] and out["status"] == "non-finite result"


def test_help_and_current_model_do_not_import_sympy():
    code = ("import sys, runtime.cli as c\n"
            "c.main(['fk', 'toz2017_offset_wrist', '--q', '0,0,0,0,0,0', '--json'])\n"
            "assert 'sympy' not in sys.modules and 'derive' not in sys.modules, sorted(m for m in sys.modules "
            "if m.startswith(('sympy', 'derive')))[:5]\n")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True, timeout=300)
    res = run_cli_process("--help", check=0)
    assert "vgt" in res.stdout and "pinching" in res.stdout


def test_same_name_different_files_in_parallel(tmp_path):
    """Two model files with one name, run side by side: each run gets its own file's kinematics."""
    planar = PLANAR.read_text()
    files = []
    for k, a2 in enumerate((0.8, 1.3)):
        d = tmp_path / f"v{k}"
        d.mkdir()
        files.append(_variant(d, _apply("a = 0.8", f"a = {a2}", planar), "arm.toml"))
    procs = [(a2, subprocess.Popen([sys.executable, "-m", "runtime", "fk", str(f), "--q", "0,0", "--json"],
                                   cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
             for _ in range(2) for a2, f in zip((0.8, 1.3), files)]
    xs = {}
    for a2, p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        xs.setdefault(a2, set()).add(round(json.loads(out)["pose"][0][3], 9))
    assert xs == {0.8: {round(1.0 + 0.8, 9)}, 1.3: {round(1.0 + 1.3, 9)}}, xs


def test_mixed_generation_is_refused(tmp_path):
    """A folder whose files do not all belong to one generation is not used."""
    from runtime.freshness import current, identify
    ident = identify(ROOT / "models/puma560.toml")
    src = ROOT / "generated/puma560"
    dst = tmp_path / "puma560"
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).write_bytes(p.read_bytes())
    assert current(dst, "puma560", ident.digest)
    c = dst / "puma560_casadi.py"
    c.write_text(c.read_text().replace("ca.cos", "ca.sin", 1))
    assert not current(dst, "puma560", ident.digest)


def test_interrupted_derive_leaves_old_or_new(tmp_path):
    """SIGINT at several moments of `python -m derive`: one line, exit 130, and the folder is whole."""
    from runtime.freshness import current, identify
    model, name = PLANAR, "ik_test_planar2"
    out = tmp_path / "gen"
    subprocess.run([sys.executable, "-m", "derive", "--out", str(out), str(model)], cwd=ROOT, check=True,
                   capture_output=True)
    ident = identify(model)
    assert current(out / name, name, ident.digest)
    for delay in (0.0, 0.2, 0.5, 1.5):   # the 2-joint arm derives in about 0.6 s
        # a different model text each time, so that the run would rewrite the folder
        m2 = tmp_path / "models" / f"{name}.toml"
        m2.parent.mkdir(exist_ok=True)
        m2.write_text(_apply("a = 0.8", f"a = {0.8 + delay + 0.01}", model.read_text()))
        p = subprocess.Popen([sys.executable, "-m", "derive", "--out", str(out), str(m2)], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        head = p.stdout.read(len("[1/1] deriving"))    # the derivation has started (the interpreter is up)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        tail, err = p.communicate(timeout=300)
        seen = f"delay {delay} s, exit {p.returncode}, stdout {head + tail!r}, stderr {err[-2000:]!r}"
        # -SIGINT: the signal came while the interpreter shut down, after the run (Python's finalisation puts the
        # default handler back); the folder must then be the new one
        assert p.returncode in (0, 130, -signal.SIGINT), seen
        assert "Traceback" not in err, seen
        if p.returncode == 130:
            assert len(err.strip().splitlines()) == 1 and "interrupted" in err, seen
        man = json.loads((out / name / f"{name}.json").read_text())
        state = man["content_sha256"]
        new = identify(m2)
        assert state in (ident.digest, new.digest), seen
        assert p.returncode != -signal.SIGINT or state == new.digest, seen
        assert current(out / name, name, state)
        ident = new if state == new.digest else ident
        assert not [q for q in out.iterdir() if q.name.startswith(f".{name}.new") or ".old-" in q.name]
