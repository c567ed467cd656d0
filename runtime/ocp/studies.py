"""Study declarations: ``[[ocp]]`` tables of a model file, validated with located errors (exit 2).

Every table has ``name`` and ``type``; the other keys depend on the type (docs/ocp.md):

* ``via_points`` (serial arms with [dynamics]): runtime/ocp/serial.py;
* ``pinching_rotate`` (pinching models): runtime/ocp/pinching.py.

The first table is the model's default study (``mechgen ocp MODEL`` without ``--study``).
"""
from __future__ import annotations

from pathlib import Path

from derive.model import ModelError, Table, load_model

from ..build import ROOT

TYPES = ("via_points", "pinching_rotate")


def declared(model_file: Path, metadata: dict) -> list[dict]:
    model = load_model(model_file, root=ROOT)
    root = model.root
    if not root.has("ocp"):
        raise model.error("ocp", "at least one [[ocp]] study table (docs/ocp.md)")
    out, seen = [], set()
    for t in root.tables("ocp"):
        name = t.name("name")
        if name in seen:
            raise t.error("name", "a name no other [[ocp]] table has", name)
        seen.add(name)
        kind = t.str("type", choices=TYPES)
        if kind == "via_points":
            from .serial import read_study
        else:
            from .pinching import read_study
        out.append({"name": name, "type": kind, **read_study(t, root, metadata)})
    return out


def pick(studies: list[dict], name: str | None, model_display: str) -> dict:
    if name is None:
        return studies[0]
    for s in studies:
        if s["name"] == name:
            return s
    raise ModelError(model_display, "ocp", f"a study named {name!r} (declared: "
                                           f"{', '.join(s['name'] for s in studies)})")


__all__ = ["declared", "pick", "Table"]
