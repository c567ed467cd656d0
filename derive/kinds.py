"""The kinds of mechanism: each kind is one derive module with ``derive(model) -> Spec``."""
from __future__ import annotations

import importlib
from pathlib import Path

from .model import Model, ModelError

KINDS = {
    "serial": "derive.serial",
    "vgt": "derive.vgt",
    "pinching": "derive.pinching",
}


def module_for(model: Model):
    kind = model.kind
    if kind not in KINDS:
        raise model.error("kind", f"one of {sorted(KINDS)}", kind)
    return importlib.import_module(KINDS[kind])


def module_file(kind: str) -> Path:
    """The source file of a kind's derive module (for make's dependency lists)."""
    return Path(__file__).parent / (KINDS[kind].split(".")[-1] + ".py")


__all__ = ["KINDS", "module_for", "module_file", "ModelError"]
