"""The kinds of mechanism and the contract each kind's derive module keeps.

A kind is a module ``derive/<kind>.py`` that defines

- ``TABLES``: the top-level keys of its model files besides the common ones (``kind``, ``name``, ``title``,
  ``units``, ``sweeps``, ``ocp``); any other key is refused with the same located message for every kind;
- ``UNITS``: the quantities its ``[units]`` table may set, each with its default unit (see
  ``derive.model.UNITS`` for the units known);
- ``CONVERTS_DEGREES = True`` if it converts angles given with ``[units] angle = "deg"`` (else refused);
- ``derive(model) -> Spec``, which builds its Spec with ``Spec(**header(model), functions=..., ...)``.

Everything else (its C runtime, Python runtime, CLI command) is listed in docs/CONTRIBUTING-kinds.md.
"""
from __future__ import annotations

import importlib

from runtime.freshness import STUDY_KEYS, content_hash

from .model import Model, ModelError
from .spec import Spec

KINDS = {
    "serial": "derive.serial",
    "vgt": "derive.vgt",
    "pinching": "derive.pinching",
}
# with the study declarations [[sweeps]] and [[ocp]], read (and validated) at run time by runtime/sweep, runtime/ocp
COMMON_KEYS = ("kind", "name", "title", "units", *STUDY_KEYS)


def module_for(model: Model):
    kind = model.kind
    if kind not in KINDS:
        raise model.error("kind", f"one of {sorted(KINDS)}", kind)
    return importlib.import_module(KINDS[kind])


def check(model: Model):
    """The checks every kind shares: a known kind, known top-level keys, a title of one line, known units."""
    module = module_for(model)
    model.root.check_keys((*COMMON_KEYS, *module.TABLES))
    model.root.text("title", default=model.name)
    units = model.units(module.UNITS)
    if units.get("angle", "rad") != "rad" and not getattr(module, "CONVERTS_DEGREES", False):
        raise model.error("units.angle", f'"rad" (kind {model.kind} reads angles in radians only)', units["angle"])
    return module


def derive(model: Model) -> Spec:
    """The spec of a model file (after the shared checks)."""
    return check(model).derive(model)


def header(model: Model) -> dict:
    """The fields of a Spec that every kind fills in the same way."""
    module = module_for(model)
    return {"model": model.name, "kind": model.kind, "source": model.display,
            "source_hash": content_hash(model.path, model.data, model.kind),
            "title": model.root.text("title", default=model.name), "units": model.units(module.UNITS)}


__all__ = ["KINDS", "COMMON_KEYS", "module_for", "check", "derive", "header", "ModelError"]
