"""Malformed model files are refused with the file, the line, the key and what was expected; exit 2."""
from __future__ import annotations

import re

import pytest

from conftest import ROOT, run_cli

GOOD = (ROOT / "models/puma560.toml").read_text()

CASES = {
    "missing_key": (GOOD.replace('convention = "standard"', ""), "serial.convention", "required"),
    "wrong_type": (GOOD.replace('a = "a2"', "a = true"), "serial.joints[1].a", "a number or an expression"),
    "row_length": (GOOD.replace('limits = ["-160*pi/180", "160*pi/180"]', "limits = [-2.7925, 0, 2.7925]"),
                   "serial.joints[0].limits", "[lower, upper]"),
    "unknown_convention": (GOOD.replace('convention = "standard"', 'convention = "craig"'),
                           "serial.convention", "one of ['modified', 'standard']"),
    "non_finite": (GOOD.replace("a2 = 0.4318", "a2 = nan"), "parameters.a2", "a finite number"),
    "unknown_kind": (GOOD.replace('kind = "serial"', 'kind = "hexapod"'), "kind", "one of"),
    "unsafe_expression": (GOOD.replace('a = "a2"', "a = \"__import__('os').system('true')\""),
                          "serial.joints[1].a", "not allowed"),
    "unknown_name": (GOOD.replace('a = "a2"', 'a = "a7"'), "serial.joints[1].a", "unknown name 'a7'"),
    "bad_tool": (GOOD + "\n[serial.tool]\nmatrix = [[1,0,0,0],[0,1,0,0],[0,0,1,0]]\n", "serial.tool.matrix",
                 "4 rows"),
    "unknown_joint_type": (GOOD.replace('type = "revolute"', 'type = "helical"', 1), "serial.joints[0].type",
                           "one of ['prismatic', 'revolute']"),
    "toml_syntax": (GOOD.replace("a2 = 0.4318", "a2 = = 0.4318"), None, "valid TOML"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_model_is_rejected_clearly(case, tmp_path):
    text, key, expected = CASES[case]
    f = tmp_path / f"{case}.toml"
    f.write_text(text)
    res = run_cli("fk", f, "--q", "0,0,0,0,0,0")
    assert res.returncode == 2, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    assert str(f) in res.stderr
    if key:
        assert f"key '{key}'" in res.stderr, res.stderr
    assert expected in res.stderr, res.stderr
    assert re.search(re.escape(str(f)) + r":\d+: ", res.stderr), "line number missing: " + res.stderr


def test_missing_file_and_unknown_model():
    res = run_cli("fk", "no/such/model.toml", "--q", "0")
    assert res.returncode == 2 and "no such model file" in res.stderr
    res = run_cli("fk", "no_such_model", "--q", "0")
    assert res.returncode == 2 and "known:" in res.stderr
