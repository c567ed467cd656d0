"""Optimal-control studies over the generated CasADi functions (IPOPT, exact derivatives assembled per kind).

    from runtime import ocp
    result = ocp.run("toz2017_offset_wrist")                  # the model's first [[ocp]] study
    result = ocp.run("yoshida2010_pinching", study="rotate_object", knots=40)

Every study transcribes its problem with the model's generated SX functions, solves it, and re-simulates the
optimal controls with the runtime C integrator at fine steps: ``result["success"]`` is true only when IPOPT
converged *and* the re-simulation holds (docs/ocp.md).  One module per kind (``serial.py``, ``pinching.py``)
holds its transcription, re-simulation and study keys; ``studies.py`` reads the declarations, ``common.py``
the KKT check, ``plots.py`` the figures.
"""
from __future__ import annotations

import time

from .common import StudyFailed, finite


def run(model_name: str, study: str | None = None, knots: int | None = None) -> dict:
    from .. import loader
    from . import studies

    model_file = loader.resolve(model_name)
    m = loader.load(model_file)
    declared = studies.declared(model_file, m.metadata)
    chosen = studies.pick(declared, study, m.name)
    t0 = time.perf_counter()
    if chosen["type"] == "via_points":
        from . import serial as kind
    else:
        from . import pinching as kind
    result = kind.solve(m, chosen, knots)
    resim = result["resimulation"]
    out = {"study": chosen["name"], "type": chosen["type"], "model": m.name,
           "success": bool(result["ipopt_success"] and resim["success"]), **result,
           "wall_seconds": time.perf_counter() - t0}
    out["verdict"] = ("solved, and the re-simulation holds" if out["success"] else
                      "IPOPT did not converge" if not result["ipopt_success"] else
                      "IPOPT converged but the re-simulated controls do not reproduce the answer")
    return finite(out), m, chosen


__all__ = ["run", "StudyFailed"]
