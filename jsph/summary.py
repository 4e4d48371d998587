"""The schema of an experiment's ``summary.json``, and the one helper that writes it.

Contract: each metric is built by one of five functions and is a flat dict with a ``name``, a
``resolution`` (a dict naming its measure, for example ``{"d_over_dp": 18}``) and ``n_particles``:

- :func:`relative_error`: our value against an **external** reference (a paper's table, published
  data, an analytic solution), with the reference's ``source``;
  ``rel_error = |ours - ref| / |ref|``.
- :func:`relative_field_error`: a relative norm of a field error against an analytic or
  published field (``rel_error`` with ``norm``, for example the L2 error of a velocity field).
- :func:`absolute_deviation`: the largest absolute deviation from external data, in named units
  (``abs_deviation``, ``units``), where a relative error is not meaningful (velocity profiles
  crossing zero).
- :func:`criterion`: a pass/fail statement (``criterion``, ``value``, ``passed``), for targets that
  are bounds ("below 1", "between 0.5 and 1.5 dp", "kissing and tumbling") rather than values.
- :func:`own_value`: a value we fitted, or compare with ourselves (a resolution study, a parameter
  calibrated to give a target), labelled by ``label``; it never carries a ``rel_error``.

:func:`write_summary` checks every metric against the schema (:func:`check_metric`) before writing,
atomically, so a summary on disk is never half written. Host-only; imports no JAX.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

OWN_LABELS = ("fitted", "self-convergence", "ours, no reference")


def _base(name, resolution, n_particles, extra):
    if not isinstance(resolution, dict) or not resolution:
        raise ValueError(f"metric {name!r}: resolution must be a dict naming its measure, e.g. "
                         f"{{'d_over_dp': 18}}, got {resolution!r}")
    if int(n_particles) <= 0:
        raise ValueError(f"metric {name!r}: n_particles = {n_particles!r} must be positive")
    out = {"name": str(name), "resolution": {k: float(v) for k, v in resolution.items()},
           "n_particles": int(n_particles)}
    out.update(extra)
    return out


def relative_error(name, ours, reference, source, *, resolution, n_particles, **extra):
    """Our value against an external reference: rel_error = |ours - reference| / |reference|.

    ``source``: where the reference number comes from (paper, table, equation). Raises for a zero
    or non-finite reference (a relative error is then meaningless: use :func:`criterion`)."""
    ours, reference = float(ours), float(reference)
    if not math.isfinite(reference) or reference == 0.0:
        raise ValueError(f"metric {name!r}: reference = {reference!r}; a relative error needs a "
                         "finite non-zero reference (use criterion() for a bound)")
    if not source:
        raise ValueError(f"metric {name!r}: the reference needs its source")
    m = _base(name, resolution, n_particles, extra)
    m.update(ours=ours, reference=reference, source=str(source),
             rel_error=abs(ours - reference) / abs(reference))
    return m


def _against_data(name, field, value, what_key, what, source, resolution, n_particles, extra):
    if not source or not what:
        raise ValueError(f"metric {name!r}: {field} needs its {what_key} and source")
    m = _base(name, resolution, n_particles, extra)
    m.update({field: float(value), what_key: str(what), "source": str(source)})
    return m


def relative_field_error(name, rel_error, norm, source, *, resolution, n_particles, **extra):
    """A relative norm of a field error, ``norm`` naming it (e.g. 'L2 over the particles')."""
    return _against_data(name, "rel_error", rel_error, "norm", norm, source, resolution,
                         n_particles, extra)


def absolute_deviation(name, deviation, units, source, *, resolution, n_particles, **extra):
    """The largest absolute deviation from external data, in ``units``."""
    return _against_data(name, "abs_deviation", deviation, "units", units, source, resolution,
                         n_particles, extra)


def criterion(name, criterion, value, passed, *, resolution, n_particles, **extra):
    """A pass/fail target: ``criterion`` (the statement), ``value`` (what was measured) and
    ``passed`` (bool)."""
    if not isinstance(passed, bool):
        raise ValueError(f"metric {name!r}: passed must be a bool, got {passed!r}")
    m = _base(name, resolution, n_particles, extra)
    m.update(criterion=str(criterion), value=float(value), passed=passed)
    return m


def own_value(name, value, label, *, resolution, n_particles, **extra):
    """A value we fitted or compare with ourselves; ``label`` is one of :data:`OWN_LABELS`."""
    if label not in OWN_LABELS:
        raise ValueError(f"metric {name!r}: label = {label!r}; allowed {OWN_LABELS}")
    m = _base(name, resolution, n_particles, extra)
    m.update(value=float(value), label=label)
    return m


def check_metric(m):
    """Raise ValueError unless ``m`` follows the schema of one of the three kinds."""
    name = m.get("name")
    for key in ("name", "resolution", "n_particles"):
        if key not in m:
            raise ValueError(f"metric {name!r} has no {key!r}")
    kinds = [k for k in ("rel_error", "abs_deviation", "criterion", "label") if k in m]
    if len(kinds) != 1:
        raise ValueError(f"metric {name!r}: exactly one of rel_error, abs_deviation, criterion, "
                         f"label expected, found {kinds}")
    if "abs_deviation" in m and not (m.get("units") and m.get("source")):
        raise ValueError(f"metric {name!r}: abs_deviation needs units and source")
    if "rel_error" in m and "norm" in m:
        if not m.get("source"):
            raise ValueError(f"metric {name!r}: a field error needs its source")
    elif "rel_error" in m:
        ref = m.get("reference")
        if not isinstance(ref, (int, float)) or ref == 0 or not m.get("source"):
            raise ValueError(f"metric {name!r}: rel_error needs a non-zero reference and source")
        want = abs(m["ours"] - ref) / abs(ref)
        if not math.isclose(m["rel_error"], want, rel_tol=1e-9, abs_tol=1e-15):
            raise ValueError(f"metric {name!r}: rel_error {m['rel_error']} != |ours - ref|/|ref| "
                             f"= {want}")
    if "criterion" in m and not isinstance(m.get("passed"), bool):
        raise ValueError(f"metric {name!r}: a criterion needs passed (bool) and value")
    if "label" in m and m["label"] not in OWN_LABELS:
        raise ValueError(f"metric {name!r}: label {m['label']!r} not in {OWN_LABELS}")


def write_summary(path, case, metrics, *, precision, device, wall_seconds, **extra):
    """Check ``metrics`` (a list from the three builders) and write ``path`` atomically.

    ``wall_seconds``: the total wall time of the runs behind the metrics; ``extra`` goes in as is
    (for example machine and git provenance)."""
    names = [m.get("name") for m in metrics]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate metric names in {case!r}: {names}")
    for m in metrics:
        check_metric(m)
    doc = {"case": case, "precision": precision, "device": device,
           "wall_seconds": float(wall_seconds), "metrics": list(metrics), **extra}
    tmp = f"{path}.tmp"
    with open(tmp, "w") as fh:
        json.dump(doc, fh, indent=1)
    os.replace(tmp, path)
    return doc


def monotone(values) -> bool:
    """Three values whose successive differences have one sign (both non-zero): the condition
    for an observed order of convergence."""
    d12, d23 = float(values[0]) - float(values[1]), float(values[1]) - float(values[2])
    return d12 * d23 > 0


def richardson(spacings, values):
    """Observed order and Richardson-extrapolated value from three resolutions (any ratios).

    ``spacings`` h_1 > h_2 > h_3 (for example dp / d) and the values f_k there. Solves
    (f_1 - f_2) / (f_2 - f_3) = (h_1^p - h_2^p) / (h_2^p - h_3^p) for the order p by bisection on
    p in [0.1, 8], then f_0 = f_3 - (f_2 - f_3) h_3^p / (h_2^p - h_3^p). Returns
    ``{"order": p, "extrapolated": f_0}``, or None where the three values do not converge
    monotonically (successive differences of opposite sign) or p falls outside that range: then
    neither an order nor an extrapolation is meaningful.
    """
    h = [float(x) for x in spacings]
    f = [float(x) for x in values]
    if len(h) != 3 or not (h[0] > h[1] > h[2] > 0):
        raise ValueError(f"richardson needs three decreasing spacings, got {spacings!r}")
    if not monotone(f):
        return None
    d12, d23 = f[0] - f[1], f[1] - f[2]
    ratio = d12 / d23

    def g(p):
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio

    lo, hi = 0.1, 8.0
    if g(lo) * g(hi) > 0:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    f0 = f[2] - d23 * h[2] ** p / (h[1] ** p - h[2] ** p)
    return {"order": p, "extrapolated": f0}


def change_over_last(t, w, fraction: float = 0.2):
    """|w(t_end) - w((1 - fraction) t_end)| of a time series (w interpolated linearly in t): how
    much a quantity still moved over the last ``fraction`` of a run (a settling check, reported
    as our own value, not an error)."""
    t, w = np.asarray(t, dtype=float), np.asarray(w, dtype=float)
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction = {fraction!r} must lie in (0, 1)")
    return float(abs(w[-1] - np.interp((1.0 - fraction) * t[-1], t, w)))
