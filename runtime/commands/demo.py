"""``mechgen demo``: every study of the three papers' mechanisms; JSON, plots and a report in ``--out``."""
from __future__ import annotations

import contextlib
import io
import json
import sys
import time

STUDIES = [
    # (title, argv) — each a mechgen command run with --json; its plots land in out/ as well
    ("Toz 2017 arm: forward kinematics and Jacobian at a sample configuration", ["fk", "toz2017_offset_wrist", "--q", "0,0.3,-0.5,0.4,0.6,0",
                                                                  "--plot", "{out}/toz2017_offset_wrist_fk.png"]),
    ("Toz 2017 arm: the paper's ALO protocol (Table 3)", ["alo-table", "toz2017_offset_wrist", "--out", "{out}"]),
    ("Toz 2017 arm: LM position IK of target P1", ["ik", "toz2017_offset_wrist",
                                                   "--position", "21.1736,-57.2067,276.4353"]),
    ("Toz 2017 arm: LM full-pose IK of a pose off the targets", ["ik", "toz2017_offset_wrist", "--pose",
                                                                 "0,0,1,150,0,1,0,-60,-1,0,0,250,0,0,0,1"]),
    ("Toz 2017 arm: every IK solution of one pose, all configurations drawn",
     ["ik", "toz2017_offset_wrist", "--all", "--pose",
      "-0.186527389789,-0.946965478348,0.261656101929,80.28815920477,0.477993816343,-0.32015661369,-0.81793743908,-45.301501834579,0.858329449802,-0.027497736792,0.512361620415,243.060519719674,0.0,0.0,0.0,1.0",
      "--plot", "{out}/toz2017_offset_wrist_ik_all.png"]),
    ("Toz 2017 arm: real-solution counts over 1000 random reachable poses",
     ["ik", "toz2017_offset_wrist", "--all", "--random", "1000", "--plot", "{out}/toz2017_offset_wrist_ik_counts.png"]),
    ("Toz 2017 arm: minimum-time motion through P1..P5 (OCP, re-simulated)",
     ["ocp", "toz2017_offset_wrist", "--out", "{out}"]),
    ("Xu 2001 truss: every inverse-kinematics solution of the paper's pose",
     ["vgt", "xu2001_triple_octahedron", "--out", "{out}"]),
    ("Yoshida 2010 pinching: 5 s of blind grasping", ["pinching", "yoshida2010_pinching", "--duration", "5",
                                                      "--out", "{out}"]),
    ("Yoshida 2010 pinching: turn the grasped object 0.05 rad and stop (OCP, re-simulated under the policy)",
     ["ocp", "yoshida2010_pinching", "--out", "{out}"]),
    ("Pinching a second object (circular left side)", ["pinching", "disc_pinching", "--duration", "5", "--out", "{out}"]),
]


def add_parser(sub):
    p = sub.add_parser("demo", help="run every study; JSON, plots and report.md in --out", description=__doc__)
    p.add_argument("--out", default="out", help="output folder (default: out)")
    return p


def run(args) -> int:
    from ..cli import main

    from ..cli import output_dir
    out = output_dir(args.out)
    report = ["# mechgen demo report", ""]
    failures = 0
    for i, (title, argv) in enumerate(STUDIES, 1):
        print(f"[{i}/{len(STUDIES)}] {title} ...", file=sys.stderr, flush=True)
        buf = io.StringIO()
        t0 = time.perf_counter()
        argv = [a.replace("{out}", str(out)) for a in argv]
        with contextlib.redirect_stdout(buf):
            code = main([*argv, "--json"])
        secs = time.perf_counter() - t0
        stem = _stem(argv)
        text = buf.getvalue()
        (out / f"{stem}.json").write_text(text)
        status = {0: "ok", 1: "ran, did not succeed"}.get(code, f"failed (exit {code})")
        failures += code not in (0, 1)
        print(f"      {status} in {secs:.1f} s -> {out / (stem + '.json')}", file=sys.stderr, flush=True)
        report += [f"## {title}", "", f"`mechgen {' '.join(argv)} --json` — {status}, {secs:.2f} s", ""]
        try:
            report += ["```json", json.dumps(_summary(json.loads(text)), indent=1)[:3000], "```", ""]
        except ValueError:
            pass
    plots = sorted(p.name for p in out.glob("*.png"))
    report += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    (out / "report.md").write_text("\n".join(report))
    print(f"report: {out / 'report.md'} ({len(plots)} plots)", file=sys.stderr)
    return 1 if failures else 0


def _stem(argv) -> str:
    """The JSON file name of a study: command and model, and for ik its mode flags (position, pose, all_pose,
    all_random), so that no two studies write one file."""
    flags = [a.lstrip("-") for a in argv[2:4] if a.startswith("--")] if argv[0] == "ik" else []
    return "_".join([argv[0], argv[1], *flags])


def _summary(obj):
    """Keep the report readable: long lists are cut to their first items."""
    if isinstance(obj, dict):
        return {k: _summary(v) for k, v in obj.items()}
    if isinstance(obj, list) and len(obj) > 8:
        return [_summary(v) for v in obj[:8]] + [f"... {len(obj) - 8} more"]
    if isinstance(obj, list):
        return [_summary(v) for v in obj]
    return obj
