"""Sweep studies of the pinching kind (``mechgen sweep MODEL --study NAME``; engine in runtime/sweep).

``grasp``: the outcome of blind grasping (runtime/pinching/sim.py) over a grid of object shapes and
controller gains.  Axes: ``shape`` (pinching model files or names, e.g. the catenary object and the disc;
``self`` is the swept model), and ``f_d_scale``, ``damping_scale``, ``gamma_scale`` (factors applied to the
shape model's [control] f_d, damping c_i and gamma_i).  With the RODAS methods (the default, ``rodas5``) the
gains are entries of the closed loop's parameter vector: a grid point is a parameter vector, nothing derived.
With ``rk4`` and ``dopri`` they are constants of the derivation, so each grid point off the model's own gains is
a model variant: a model file written under build/sweep_variants/ (the shape's file with its [control] values
replaced) that the loader derives and compiles once, on the worker that needs it (tens of seconds; then
cached).  Recorded per point: the outcome (``settled``: the run reached
the end with every velocity below ``settle_velocity``; ``contact lost``: a normal force reached zero;
``moving``: neither; ``failed``: initialisation or integration stopped otherwise), the object's final angle,
the time after which every velocity stays below ``settle_velocity`` (NaN if never), final forces f1, f2 and
the largest constraint violation.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np

from ..sweep.grid import Grid
from ..sweep.registry import Study

OUTCOMES = ("settled", "moving", "contact lost", "failed")
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write a non-finite number ({v}) to a model file")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)            # a TOML basic string (JSON escapes are valid TOML escapes)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to a model file")


def _toml_key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def toml_dumps(data: dict, prefix: str = "") -> str:
    """TOML text of parsed TOML data (tables as [headers], arrays of tables as [[headers]])."""
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict) and not _is_table_array(v)]
    for k, v in data.items():
        path = f"{prefix}{_toml_key(k)}"
        if isinstance(v, dict):
            lines += ["", f"[{path}]", toml_dumps(v, path + ".")]
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{path}]]", toml_dumps(item, path + ".")]
    return "\n".join(x for x in lines if x is not None).strip("\n") + "\n"


def variant_file(shape_file: Path, scales: tuple[float, float, float]) -> Path:
    """The model file of ``shape_file`` with its gains scaled (f_d, damping, gamma), written once."""
    import tomllib
    from ..build import BUILD
    text = shape_file.read_text(encoding="utf-8")
    data = tomllib.loads(text)
    ctl = dict(data["control"])
    ctl["f_d"] = float(ctl["f_d"]) * scales[0]
    ctl["damping"] = [float(c) * scales[1] for c in ctl["damping"]]
    ctl["gamma"] = [float(g) * scales[2] for g in ctl["gamma"]]
    data["control"] = ctl
    data.pop("sweeps", None)
    tag = hashlib.sha256((text + json.dumps(scales)).encode()).hexdigest()[:10]
    data["name"] = f"{data['name']}_g{tag}"
    data["title"] = (f"{data.get('title', data['name'])}; gains scaled by f_d x{scales[0]:g}, damping "
                     f"x{scales[1]:g}, gamma x{scales[2]:g}")
    path = BUILD / "sweep_variants" / f"{data['name']}.toml"
    body = (f"# A sweep variant of {shape_file.name}: [control] gains scaled; written by runtime/pinching/sweep.py\n"
            + toml_dumps(data))
    if not path.exists() or path.read_text(encoding="utf-8") != body:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(body, encoding="utf-8")
        tmp.replace(path)
    return path


# The RODAS methods run the parametrised closed loop (p holds the gains): a gain variant is a parameter vector.
# The fixed-step and Dormand-Prince routes run functions with the gains baked in: a variant is a derived model.
PARAMETRISED = ("rodas", "rodas5")
METHODS = ("rodas5", "rodas", "dopri", "rk4")


def gain_parameters(m, scales: tuple[float, float, float]) -> dict[str, float]:
    """The closed loop's gain parameters of model ``m`` scaled by (f_d, damping, gamma), by name."""
    ctl = m.metadata["control"]
    out = {"f_d": ctl["f_d"] * scales[0]}
    for i in range(2):
        out[f"c_{i + 1}"] = ctl["damping"][i] * scales[1]
        out[f"gamma_{i + 1}"] = ctl["gamma"][i] * scales[2]
    return out


def _shape_file(shape: str, model_ref: str) -> Path:
    from ..loader import resolve
    return Path(resolve(model_ref if shape == "self" else shape))


def settle_time(t: np.ndarray, speed: np.ndarray, tol: float) -> float:
    """The first sample time after which every later sample has max |velocity| < tol (NaN if the last doesn't)."""
    above = np.flatnonzero(speed >= tol)
    if above.size == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return float("nan")
    return float(t[above[-1] + 1])


def grasp(model_ref: str, plan: dict, start: int, stop: int) -> dict:
    from ..loader import load
    from .sim import PinchError, simulate
    opts = plan["options"]
    pts = Grid.from_json(plan["grid"]).points(start, stop)
    n = stop - start
    outcome, error = [""] * n, [""] * n
    cols = {k: np.full(n, np.nan) for k in ("f_d", "damping", "gamma", "final_theta", "settle_time", "t_end",
                                             "f1", "f2", "max_velocity", "max_violation")}
    for i in range(n):
        scales = (float(pts["f_d_scale"][i]), float(pts["damping_scale"][i]), float(pts["gamma_scale"][i]))
        try:
            base = _shape_file(str(pts["shape"][i]), model_ref)
            if opts["method"] in PARAMETRISED:
                m = load(base)
                gains = gain_parameters(m, scales)
            else:
                m = load(base if scales == (1.0, 1.0, 1.0) else variant_file(base, scales))
                gains = gain_parameters(m, (1.0, 1.0, 1.0))
            cols["f_d"][i], cols["damping"][i], cols["gamma"][i] = gains["f_d"], gains["c_1"], gains["gamma_1"]
            duration = opts["duration"] if opts["duration"] > 0 else m.metadata["simulation"]["duration"]
            res = simulate(m, duration, method=opts["method"], raise_on_failure=False,
                           params=gains if opts["method"] in PARAMETRISED else None)
        except PinchError as e:
            outcome[i], error[i] = "failed", str(e)[:300]
            continue
        except Exception as e:      # recorded per point and counted in the summary
            outcome[i], error[i] = "failed", f"{type(e).__name__}: {e}"[:300]
            continue
        speed = np.max(np.abs(res.u()), axis=1)
        nq = res.nq
        cols["final_theta"][i] = res.z[-1, nq - 1]
        cols["t_end"][i] = res.t[-1]
        cols["f1"][i], cols["f2"][i] = res.multipliers[-1, 0], res.multipliers[-1, 1]
        cols["max_velocity"][i] = speed[-1]
        cols["max_violation"][i] = res.max_violation
        if res.status == 0:
            cols["settle_time"][i] = settle_time(res.t, speed, opts["settle_velocity"])
            outcome[i] = "settled" if speed[-1] < opts["settle_velocity"] else "moving"
        elif "contact" in res.status_text.lower():
            outcome[i] = "contact lost"
        else:
            outcome[i], error[i] = "failed", res.status_text
    out = {"shape": [plan["model"] if s == "self" else str(s) for s in pts["shape"]]}
    out.update({a: pts[a].astype(float) for a in ("f_d_scale", "damping_scale", "gamma_scale")})
    out.update(cols)
    out["outcome"], out["error"] = outcome, error
    return out


def summarise_grasp(table, plan: dict) -> dict:
    outcome = table.column("outcome").to_pylist()
    shape = table.column("shape").to_pylist()
    st = table.column("settle_time").to_numpy()
    th = table.column("final_theta").to_numpy()
    by_shape = {}
    for s in dict.fromkeys(shape):
        rows = [i for i, x in enumerate(shape) if x == s]
        settled = [i for i in rows if outcome[i] == "settled"]
        by_shape[s] = {"points": len(rows), **{o: sum(outcome[i] == o for i in rows) for o in OUTCOMES},
                       "settle_time_median": float(np.median(st[settled])) if settled else None,
                       "final_theta_range": [float(th[settled].min()), float(th[settled].max())] if settled else None}
    return {"points": table.num_rows, "outcomes": {o: outcome.count(o) for o in OUTCOMES}, "by_shape": by_shape,
            "first_errors": [e for e in table.column("error").to_pylist() if e][:3],
            "settle_velocity": plan["options"]["settle_velocity"]}


def plot_grasp(table, plan: dict, out: Path, stem: str) -> list:
    """Per shape: outcome and time to settle over the two gain axes with the most points."""
    from ..plots import plt, save
    grid = Grid.from_json(plan["grid"])
    shape = grid.shape
    gains = [1, 2, 3]
    big = sorted(sorted(gains, key=lambda i: -shape[i])[:2])
    sl_names = [grid.axes[i].name for i in big]
    code = {o: k for k, o in enumerate(OUTCOMES)}
    out_codes = np.array([code.get(o, 3) for o in table.column("outcome").to_pylist()]).reshape(shape)
    settle = table.column("settle_time").to_numpy().reshape(shape)
    theta = np.degrees(table.column("final_theta").to_numpy().reshape(shape))
    ns = shape[0]
    fig, axes = plt.subplots(ns, 3, figsize=(13, 3.8 * ns), squeeze=False, layout="constrained")
    colors = plt.matplotlib.colors.ListedColormap(["tab:green", "tab:olive", "tab:red", "tab:gray"])
    for s in range(ns):
        sl = tuple(s if k == 0 else slice(None) if k in big else 0 for k in range(4))
        ai, aj = grid.axes[big[0]].values, grid.axes[big[1]].values
        for ax, img, title, kw in ((axes[s, 0], out_codes[sl], "outcome", {"cmap": colors, "vmin": -0.5, "vmax": 3.5}),
                                   (axes[s, 1], settle[sl], "time to settle [s] (blank: never)", {"cmap": "viridis"}),
                                   (axes[s, 2], theta[sl], "final object angle [deg]", {"cmap": "coolwarm"})):
            if len(ai) == 1 and len(aj) == 1:
                img = np.asarray(img).reshape(1, 1)
            m = ax.pcolormesh(np.arange(len(aj)), np.arange(len(ai)), np.asarray(img).reshape(len(ai), len(aj)),
                              shading="nearest", **kw)
            ax.set_xticks(range(len(aj)), [f"{v:g}" for v in aj]), ax.set_yticks(range(len(ai)), [f"{v:g}" for v in ai])
            ax.set_xlabel(sl_names[1]), ax.set_ylabel(sl_names[0]), ax.grid(False)
            name = grid.axes[0].values[s]
            ax.set_title(f"{plan['model'] if name == 'self' else name}: {title}", fontsize=9)
            cb = fig.colorbar(m, ax=ax)
            if title == "outcome":
                cb.set_ticks(range(4), labels=list(OUTCOMES))
    fig.suptitle(f"{plan['model']}: grasp outcome over shapes and gains ({table.num_rows} runs)", fontsize=10)
    return [save(fig, out / f"{stem}_outcome.png")]


def check_grasp(plan: dict) -> None:
    from ..freshness import identify
    from ..loader import ModelNotFound, resolve
    options = plan["options"]
    if options["method"] not in METHODS:
        raise ValueError(f"options.method must be one of {', '.join(map(repr, METHODS))} (rk4 and dopri derive "
                         f"a model per gain variant), got {options['method']!r}")
    if not 0 <= options["duration"] <= 3600:
        raise ValueError(f"options.duration must be in [0, 3600] s (0: the model's), got {options['duration']}")
    if not options["settle_velocity"] > 0:
        raise ValueError(f"options.settle_velocity must be > 0, got {options['settle_velocity']}")
    axes = {a["name"]: a["values"] for a in plan["grid"]}
    for name in ("f_d_scale", "damping_scale", "gamma_scale"):
        if not all(0 < v <= 1e3 for v in axes[name]):
            raise ValueError(f"{name}: factors must be in (0, 1000], got {axes[name]}")
    for shape in axes["shape"]:
        if shape == "self":
            continue
        try:
            ident = identify(resolve(shape))
        except ModelNotFound as e:
            raise ValueError(f"shape {shape!r}: {e}") from None
        kind = ident.kind if ident else "unreadable"
        if kind != "pinching":
            raise ValueError(f"shape {shape!r} is a {kind} model, not a pinching one")


STUDIES = {
    "grasp": Study(
        kind="pinching", type="grasp", doc="grasp outcome over object shapes and controller gains",
        sampling="grid", evaluate=grasp, summarise=summarise_grasp, plot=plot_grasp, chunk=1, unit="runs",
        axes={"shape": ("self",), "f_d_scale": (1.0,), "damping_scale": (1.0,), "gamma_scale": (1.0,)},
        options={"duration": 0.0, "method": "rodas5", "settle_velocity": 1e-3}, check=check_grasp),
}
