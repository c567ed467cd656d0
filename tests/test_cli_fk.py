"""``mechgen fk``: JSON layout, agreement with the loader, a new robot on demand, clear errors."""
from __future__ import annotations

import numpy as np

import runtime

from conftest import run_cli, run_json


def test_fk_json_matches_loader():
    q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]
    out = run_json("fk", "toz2017_offset_wrist", "--q", ",".join(map(str, q)))
    m = runtime.load("toz2017_offset_wrist")
    assert out["model"] == "toz2017_offset_wrist" and out["q"] == q
    assert np.array(out["pose"]).shape == (4, 4) and np.array(out["jacobian"]).shape == (6, 6)
    assert np.allclose(out["pose"], m.fk_pose(q), rtol=0, atol=1e-12)
    assert np.allclose(out["jacobian"], m.jacobian_geometric(q), rtol=0, atol=1e-12)


def test_fk_new_robot_file_is_generated_on_demand(tmp_path):
    f = tmp_path / "planar2.toml"
    f.write_text('kind = "serial"\nname = "planar2_ondemand"\n[units]\nlength = "m"\n[serial]\n'
                 'convention = "standard"\n[[serial.joints]]\ntype = "revolute"\na = 1.0\n'
                 '[[serial.joints]]\ntype = "revolute"\na = 0.5\n')
    res = run_cli("fk", f, "--q", "0.5,0.25", "--json", check=0)
    import json
    out = json.loads(res.stdout)
    x = np.cos(0.5) + 0.5 * np.cos(0.75)
    y = np.sin(0.5) + 0.5 * np.sin(0.75)
    assert np.allclose(np.array(out["pose"])[:2, 3], [x, y], atol=1e-14)
    assert np.allclose(np.array(out["jacobian"])[:2], [[-y, -0.5 * np.sin(0.75)], [x, 0.5 * np.cos(0.75)]])


def test_fk_bad_numbers_exit_2():
    for q in ("1,2,3", "a,b,c,d,e,f", "nan,0,0,0,0,0"):
        res = run_cli("fk", "toz2017_offset_wrist", "--q", q)
        assert res.returncode == 2 and "Traceback" not in res.stderr and "--q" in res.stderr


def test_lists_may_start_with_a_negative_number():
    out = run_json("fk", "toz2017_offset_wrist", "--q", "-0.5,0,0,0,0,0")
    assert out["q"][0] == -0.5
