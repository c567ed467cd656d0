"""Freshness by content (runtime/freshness.py): what changes the hash, what does not, and what make does with it."""
from __future__ import annotations

import shutil
import subprocess
import sys

from conftest import ROOT
from runtime import freshness
from runtime.freshness import current, derive_modules, identify

MODELS = sorted((ROOT / "models").glob("*.toml"))


def test_generated_is_current_for_every_model():
    for p in MODELS:
        ident = identify(p)
        assert ident is not None and current(ROOT / "generated" / ident.name, ident.name, ident.digest), p


def test_zoo_generated_is_current_and_loaded_without_deriving():
    """tests/generated/ (the zoo's committed code, the folder beside tests/models/) is current, and the loader
    takes it from there: loading a zoo model imports no SymPy."""
    zoo_gen = sorted(p for p in (ROOT / "tests" / "generated").iterdir() if not p.name.startswith("."))
    assert len(zoo_gen) >= 7
    for d in zoo_gen:
        ident = identify(ROOT / "tests" / "models" / f"{d.name}.toml")
        assert ident is not None and current(d, ident.name, ident.digest), d
    code = ("import sys, runtime; m = runtime.load(sys.argv[1]); print(m.directory); "
            "assert 'sympy' not in sys.modules and 'derive' not in sys.modules")
    res = subprocess.run([sys.executable, "-c", code, str(ROOT / "tests/models/ik_test_planar2.toml")], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(ROOT / "tests" / "generated" / "ik_test_planar2")


def test_comment_and_layout_edits_do_not_change_the_hash(tmp_path):
    text = (ROOT / "models/puma560.toml").read_text()
    a = tmp_path / "puma.toml"
    a.write_text(text)
    h0 = identify(a).digest
    a.write_text("# a new comment\n" + text.replace("a2 = 0.4318", "a2 = 0.4318        # trailing comment"))
    assert identify(a).digest == h0
    a.write_text(text.replace("a2 = 0.4318", "a2 = 0.43180000001"))
    assert identify(a).digest != h0


def test_kind_modules_followed_through_imports():
    serial = {p.name for p in derive_modules("serial")}
    vgt = {p.name for p in derive_modules("vgt")}
    pinching = {p.name for p in derive_modules("pinching")}
    shared = {"emit.py", "spec.py", "model.py", "expr.py", "kinds.py"}
    assert shared <= serial and shared <= vgt and shared <= pinching
    assert "dh.py" in serial and "dh.py" not in vgt and "dh.py" not in pinching
    assert "resultant.py" in vgt and "lagrange.py" in pinching and "lagrange.py" not in serial
    assert "vgt.py" not in serial and "serial.py" not in pinching


def test_absolute_imports_are_followed(tmp_path, monkeypatch):
    d = tmp_path / "derive"
    d.mkdir()
    for name in ("emit.py", "spec.py", "model.py", "expr.py", "kinds.py", "dh.py", "lagrange.py"):
        (d / name).write_text("")
    (d / "newkind.py").write_text("from derive import dh\nimport derive.lagrange\n")
    monkeypatch.setattr(freshness, "DERIVE", d)
    names = {p.name for p in freshness.derive_modules("newkind")}
    assert {"dh.py", "lagrange.py", "newkind.py"} <= names


def test_template_and_derive_edits_change_the_hash(tmp_path, monkeypatch):
    p = ROOT / "models/toz2017_offset_wrist.toml"
    h0 = identify(p).digest
    templates = tmp_path / "templates"
    shutil.copytree(ROOT / "templates", templates)
    monkeypatch.setattr(freshness, "TEMPLATES", templates)
    assert identify(p).digest == h0
    (templates / "model.c.j2").write_text((templates / "model.c.j2").read_text() + "\n")
    assert identify(p).digest != h0


def test_versions_are_part_of_the_hash(monkeypatch):
    p = ROOT / "models/puma560.toml"
    h0 = identify(p).digest
    monkeypatch.setattr(freshness, "_versions", lambda: "sympy==0.0.0")
    assert identify(p).digest != h0


def test_make_derives_nothing_when_current():
    res = subprocess.run([sys.executable, "-m", "derive", "--stale", *map(str, MODELS)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "nothing to derive" in res.stdout, res.stdout + res.stderr
    res = subprocess.run([sys.executable, "-c", "import sys, runtime.freshness, derive.__main__ as m;"
                          "m.main(['--stale', *sys.argv[1:]]); assert 'sympy' not in sys.modules",
                          *map(str, MODELS)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def test_fresh_fails_on_an_edited_generated_file(tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(ROOT / "generated" / "puma560", out / "puma560")
    model = ROOT / "models/puma560.toml"
    ok = subprocess.run([sys.executable, "-m", "derive", "--fresh", "--out", str(out), str(model)], cwd=ROOT,
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stdout
    c = out / "puma560" / "puma560.c"
    c.write_text(c.read_text().replace("cos(", "sin(", 1))
    bad = subprocess.run([sys.executable, "-m", "derive", "--fresh", "--out", str(out), str(model)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "stale" in bad.stdout


def test_loader_uses_generated_for_a_comment_edit():
    """A comment added to a model in models/ keeps generated/ current: the loader derives nothing."""
    import runtime
    from runtime import loader
    p = ROOT / "models/puma560.toml"
    text = p.read_text()
    try:
        p.write_text(text + "\n# a comment added by a user\n")
        assert loader._generated_dir(p) == ROOT / "generated" / "puma560"
        assert runtime.load("puma560").directory == ROOT / "generated" / "puma560"
    finally:
        p.write_text(text)
