# SPDX-License-Identifier: MIT
"""Fibre surface-pressure bounds along streamlines and the void-nucleation risk (spec 07 §2.6, §8).

Input: a :class:`fenicsvoid.coupling.frames.FibreHistory` (one streamline, all initial angles)
and its :class:`fenicsvoid.coupling.streamlines.Streamline`. All pressures are in the macro
gauge (0 = atmospheric, spec 07 §1.3); ``ΔP = p − p_ψ``.

* Per (streamline, θ0): overall extremes of ΔP_min, ΔP_max (and of the absolute p_min, p_max),
  the time, streamline position and zone where they occur, and whether the surface point is at
  a tip (spec 07 §2.6).
* Loc. 1 / Loc. 2 (spec 07 §2.6 [CHOICE]): the extreme of ΔP in window A = [start, Zone 1 +
  0.5 D of arc length] and window B = [Zone 2, Zone 3] (to the end if Zone 3 is not reached);
  None where a window does not exist (no Zone 1 / Zone 2 on the streamline).
* Aggregation across θ0: mean, median, min, max (Fig. 7.10: mean and median).
* Orientation relative to the streamline, ``θ_rel = fold(θ − atan2(u_y, u_x))`` in (−π/2, π/2],
  at the nodes nearest to Zones 1–3.
* Void-nucleation risk (beyond the dissertation, issue 6): for a critical pressure p_c (same gauge,
  e.g. the vapour pressure of dissolved moisture at melt temperature), a fibre is "at risk" if its
  tip pressure p_tip(t) falls below p_c at some node. Per streamline: the fraction of fibres
  (initial angles) at risk; where: the position and zone of each fibre's first crossing; and, per
  node, the fraction of fibres below p_c then (the risk map over the domain).
* Margin to nucleation (issue 16): ``m = p_tip − p_crit`` (A, M) with p_crit from
  :mod:`fenicsvoid.coupling.nucleation`. Per streamline: ``margin_min`` (over angles and time),
  ``margin_mean`` (the mean over angles of each fibre's minimum: how far the typical fibre
  stays from p_crit), and the residence time with ``m < 0``, mean and max over angles
  (:func:`time_below`: p_tip linear between the output nodes, so the crossing times are
  interpolated and the time is exact for a piecewise-linear history). The risk fraction
  saturates at 1 once every fibre dips below p_crit somewhere; the margin and the time below
  keep separating streamlines there. :func:`margin_map` gives the margin at the streamline
  nodes (min or mean over angles) for the map over the nozzle. Main job (22 + 1 streamlines ×
  13 angles, Jeffery path, p_crit = −101325 Pa): the risk fraction is 0.92–1.00 on every
  streamline (0.993 overall), while ``margin_min`` runs from −0.30 MPa (ψc) to −1.69 MPa (ψ22,
  in a corner disk; −1.13 MPa outside), ``margin_mean`` from −0.23 to −1.64 MPa and
  ``time_below_critical`` from 13 to 34 ms; only 3.6 % of the nodes (worst angle) are below.
* Corner singularities (spec 07 §1.7): the lips are stick-slip corners (stress ~ r^(-1/2)) and
  the contact point a moving contact line; L sampled there grows under mesh refinement. A node
  within ``corner_radius`` (default D/20 in the scene) of a singular point is *flagged*; the
  per-streamline summary gives the minimum both over all nodes and over the unflagged nodes,
  and whether the overall minimum is flagged (the values are kept, not clipped).
"""

import math

import numpy as np

from fenicsvoid.coupling import frames

__all__ = ["aggregate", "corner_mask", "critical_margin", "extremes", "location_extremes",
           "margin", "margin_map", "node_margin", "relative_orientation", "risk_map",
           "streamline_summary", "time_below", "void_risk", "windows"]


def aggregate(values):
    """Mean, median, min and max over initial angles of (A,) values (NaN ignored)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": None, "median": None, "min": None, "max": None}
    return {"mean": float(np.mean(v)), "median": float(np.median(v)), "min": float(v.min()),
            "max": float(v.max())}


def _where(hist, line, k):
    node = int(hist.index[k])
    return {"t": float(hist.t[k]), "x": hist.x[k].tolist(), "zone": str(line.zone[node]),
            "s": float(line.s[node])}


def extremes(hist, line):
    """Per-angle overall extremes of the fibre surface pressure (spec 07 §2.6).

    Returns:
        list (one per θ0) of dicts: ``dp_min``, ``dp_max`` (Pa), ``p_min``, ``p_max`` (absolute,
        Pa), ``at_min`` / ``at_max`` (t, x, zone, s of the node) and ``tip_min``, ``tip_max``
        (bool).
    """
    out = []
    for j in range(len(hist.theta0)):
        kmin = int(np.argmin(hist.dp_min[j]))
        kmax = int(np.argmax(hist.dp_max[j]))
        kpmin = int(np.argmin(hist.p_min[j]))
        kpmax = int(np.argmax(hist.p_max[j]))
        out.append({"theta0": float(hist.theta0[j]),
                    "dp_min": float(hist.dp_min[j, kmin]), "dp_max": float(hist.dp_max[j, kmax]),
                    "at_dp_min": _where(hist, line, kmin), "at_dp_max": _where(hist, line, kmax),
                    "tip_min": bool(hist.min_at_tip[j, kmin]),
                    "tip_max": bool(hist.max_at_tip[j, kmax]),
                    "p_min": float(hist.p_min[j, kpmin]), "p_max": float(hist.p_max[j, kpmax]),
                    "at_min": _where(hist, line, kpmin), "at_max": _where(hist, line, kpmax)})
    return out


def windows(hist, line, *, capillary_width):
    """Boolean node masks (M,) of window A (Loc. 1) and B (Loc. 2), or None (spec 07 §2.6).

    Args:
        hist: fibre history.
        line: its streamline.
        capillary_width: D, m (window A reaches 0.5 D of arc length past Zone 1).
    """
    s = line.s[hist.index]
    A = B = None
    z1, z2, z3 = (line.zones[k] for k in ("zone1", "zone2", "zone3"))
    if z1 is not None:
        s1 = float(np.interp(z1["t"], line.t, line.s))
        A = s <= s1 + 0.5 * float(capillary_width)
    if z2 is not None:
        t_end = z3["t"] if z3 is not None else hist.t[-1]
        B = (hist.t >= z2["t"]) & (hist.t <= t_end)
        if not B.any():
            B = None
    return A, B


def location_extremes(hist, line, *, capillary_width):
    """Loc. 1 and Loc. 2 extremes of ΔP per angle and aggregated (spec 07 §2.6, L4402–4404).

    Returns:
        dict ``{"loc1": ..., "loc2": ...}``, each None (window absent) or a dict with per-angle
        ``dp_min``, ``dp_max`` (A,) Pa, ``x_min`` (A, 2) m, and their :func:`aggregate`.
    """
    res = {}
    for name, mask in zip(("loc1", "loc2"), windows(hist, line, capillary_width=capillary_width),
                          strict=True):
        if mask is None:
            res[name] = None
            continue
        idx = np.flatnonzero(mask)
        dmin, dmax = hist.dp_min[:, idx], hist.dp_max[:, idx]
        kmin = idx[np.argmin(dmin, axis=1)]
        res[name] = {"dp_min": dmin.min(axis=1), "dp_max": dmax.max(axis=1),
                     "x_min": hist.x[kmin], "dp_min_stats": aggregate(dmin.min(axis=1)),
                     "dp_max_stats": aggregate(dmax.max(axis=1))}
    return res


def relative_orientation(hist, line):
    """θ_rel = fold(θ − atan2(u_y, u_x)) (A,) at the nodes nearest to Zones 1–3 (None if absent)."""
    out = {}
    for key in ("zone1", "zone2", "zone3"):
        z = line.zones[key]
        if z is None:
            out[key] = None
            continue
        k = int(np.argmin(np.abs(hist.t - z["t"])))
        u = line.u[hist.index[k]]
        out[key] = frames.fold(hist.theta[:, k] - math.atan2(u[1], u[0]))
    return out


def void_risk(hist, line, critical_pressure):
    """Fraction of fibres whose tip pressure falls below p_c, and where (issue 6, spec 07 §8).

    Args:
        hist: fibre history.
        line: its streamline.
        critical_pressure: p_c, Pa (macro gauge).

    Returns:
        dict: ``fraction`` (of initial angles at risk), ``first`` (per angle: None or t, x, zone
        of the first node with p_tip < p_c), ``node_fraction`` (M,) fraction below p_c at each
        node, ``x`` (M, 2) node positions.
    """
    below = hist.p_tip < float(critical_pressure)
    first = []
    for j in range(len(hist.theta0)):
        k = np.flatnonzero(below[j])
        first.append(None if k.size == 0 else _where(hist, line, int(k[0])))
    return {"fraction": float(np.mean(below.any(axis=1))), "first": first,
            "node_fraction": below.mean(axis=0), "x": hist.x}


def risk_map(histories, lines, critical_pressure):
    """Risk map over the flow domain: node positions (P, 2) and fraction below p_c (P,)."""
    xs, fs = [], []
    for hist, line in zip(histories, lines, strict=True):
        r = void_risk(hist, line, critical_pressure)
        xs.append(r["x"])
        fs.append(r["node_fraction"])
    return np.vstack(xs), np.concatenate(fs)


def margin(hist, critical_pressure):
    """Margin to nucleation ``p_tip − p_crit`` (A, M), Pa (negative: below p_crit)."""
    return hist.p_tip - float(critical_pressure)


def time_below(t, values):
    """Time with ``values < 0`` along t, values linear between the nodes (exact for them).

    On an interval with end values f0, f1 the part below zero is
    ``(max(−f0, 0) + max(−f1, 0)) / (|f0| + |f1|)`` of its length (1 if both are negative,
    0 if neither is, the interpolated crossing otherwise; 0 if both are zero).

    Args:
        t: (M,) node times, s, non-decreasing.
        values: (..., M), e.g. the margin (A, M).

    Returns:
        (...,) time below zero, s.
    """
    t = np.asarray(t, dtype=float)
    f = np.asarray(values, dtype=float)
    if f.shape[-1] != t.shape[0]:
        raise ValueError(f"values: expected (..., {t.shape[0]}) over the times, found shape "
                         f"{f.shape}")
    if t.size < 2:
        return np.zeros(f.shape[:-1])
    f0, f1 = f[..., :-1], f[..., 1:]
    neg = np.maximum(-f0, 0.0) + np.maximum(-f1, 0.0)
    total = np.abs(f0) + np.abs(f1)
    frac = np.divide(neg, total, out=np.zeros_like(total), where=total > 0)
    return np.sum(frac * np.diff(t), axis=-1)


def critical_margin(hist, line, critical_pressure):
    """Margin to nucleation and time below p_crit on one streamline (issue 16).

    Args:
        hist: fibre history.
        line: its streamline.
        critical_pressure: p_crit, Pa (macro gauge).

    Returns:
        dict: ``margin_min`` (min over angles and nodes of p_tip − p_crit, Pa),
        ``margin_mean`` (mean over angles of each angle's minimum, Pa), ``time_below_critical``
        and ``time_below_critical_max`` (mean and max over angles of the time with
        p_tip < p_crit, s), ``x_at_margin_min`` (m), ``zone_at_margin_min``,
        ``theta0_at_margin_min`` (rad), and per angle ``margin_min_per_angle`` (A,) and
        ``time_below_per_angle`` (A,).
    """
    m = margin(hist, critical_pressure)
    per_angle = m.min(axis=1)
    below = time_below(hist.t, m)
    j, k = np.unravel_index(int(np.argmin(m)), m.shape)
    w = _where(hist, line, int(k))
    return {"margin_min": float(m[j, k]), "margin_mean": float(np.mean(per_angle)),
            "time_below_critical": float(np.mean(below)),
            "time_below_critical_max": float(np.max(below)),
            "x_at_margin_min": w["x"], "zone_at_margin_min": w["zone"],
            "theta0_at_margin_min": float(hist.theta0[j]),
            "margin_min_per_angle": per_angle, "time_below_per_angle": below}


_OVER = {"min": np.min, "mean": np.mean}


def node_margin(hist, critical_pressure, *, over="min"):
    """Margin p_tip − p_crit at the nodes (M,), Pa: min (the worst fibre) or mean over angles."""
    if over not in _OVER:
        raise ValueError(f"over: expected one of {', '.join(_OVER)}, found {over!r}")
    return _OVER[over](margin(hist, critical_pressure), axis=0)


def margin_map(histories, critical_pressure, *, over="min"):
    """Margin map over the flow domain: node positions (P, 2), m, and margin (P,), Pa.

    Args:
        histories: fibre histories (one per streamline).
        critical_pressure: p_crit, Pa (macro gauge).
        over: ``"min"`` (the worst initial angle at each node) or ``"mean"`` over angles.
    """
    histories = list(histories)
    if not histories:
        return np.empty((0, 2)), np.empty(0)
    return (np.vstack([h.x for h in histories]),
            np.concatenate([node_margin(h, critical_pressure, over=over) for h in histories]))


def corner_mask(x, corners, radius):
    """Points of x (M, 2) within ``radius`` of a singular point (spec 07 §1.7).

    Returns:
        ``(flagged, distance)``: (M,) booleans and the distance (M,) to the nearest singular
        point (inf without singular points).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    c = np.asarray(corners if corners is not None else (), dtype=float).reshape(-1, 2)
    if c.size == 0:
        return np.zeros(len(x), dtype=bool), np.full(len(x), math.inf)
    d = np.min(np.linalg.norm(x[:, None, :] - c[None], axis=2), axis=1)
    return d < float(radius), d


def _outside_corners(hist, line, corners, radius):
    """Summary keys of the minimum with the flagged nodes left out (spec 07 §1.7)."""
    flagged, dist = corner_mask(hist.x, corners, radius)
    p = np.where(flagged[None, :], np.inf, hist.p_min)
    j, k = np.unravel_index(int(np.argmin(hist.p_min)), hist.p_min.shape)
    out = {"min_in_corner": bool(flagged[k]), "corner_distance_at_min": float(dist[k]),
           "corner_fraction": float(np.mean(flagged))}
    if np.isfinite(p).any():
        j, k = np.unravel_index(int(np.argmin(p)), p.shape)
        w = _where(hist, line, int(k))
        out.update({"p_fibre_min_outside_corners": float(p[j, k]),
                    "x_at_min_outside_corners": w["x"], "zone_at_min_outside_corners": w["zone"],
                    "theta0_at_min_outside_corners": float(hist.theta0[j])})
    else:
        out.update({"p_fibre_min_outside_corners": None, "x_at_min_outside_corners": None,
                    "zone_at_min_outside_corners": None, "theta0_at_min_outside_corners": None})
    return out


def streamline_summary(hist, line, *, capillary_width=None, critical_pressure=None,
                       corners=None, corner_radius=None):
    """The per-streamline entry of ``summary.json`` (issue 6) plus Loc. 1/2 and risk.

    Returns:
        dict with ``id``, ``label``, ``residence_time`` (s), ``p_fibre_min``, ``p_fibre_max``
        (absolute, Pa, over all angles and nodes), ``x_at_min`` (m), ``zone_at_min``,
        ``dp_min`` / ``dp_max`` aggregates, ``min_at_tips`` / ``max_at_tips`` (the overall
        extreme of every angle at a tip), ``loc1`` / ``loc2`` aggregates and, with p_c,
        ``risk_fraction`` and the margin keys of :func:`critical_margin` (``margin_min``,
        ``margin_mean``, ``time_below_critical``, ``time_below_critical_max``,
        ``x_at_margin_min``, ``zone_at_margin_min``, ``theta0_at_margin_min``; Pa, s, m, rad);
        with corners and p_c also ``margin_min_outside_corners`` (Pa, None if every node is
        flagged).
    """
    ext = extremes(hist, line)
    j = int(np.argmin([e["p_min"] for e in ext]))
    out = {"id": line.id, "label": line.label, "model": hist.model,
           "residence_time": float(line.residence_time),
           "p_fibre_min": ext[j]["p_min"], "p_fibre_max": max(e["p_max"] for e in ext),
           "x_at_min": ext[j]["at_min"]["x"], "zone_at_min": ext[j]["at_min"]["zone"],
           "theta0_at_min": ext[j]["theta0"],
           "dp_min": aggregate([e["dp_min"] for e in ext]),
           "dp_max": aggregate([e["dp_max"] for e in ext]),
           "min_at_tips": bool(all(e["tip_min"] for e in ext)),
           "max_at_tips": bool(all(e["tip_max"] for e in ext))}
    if capillary_width is not None:
        locs = location_extremes(hist, line, capillary_width=capillary_width)
        for name, v in locs.items():
            out[name] = None if v is None else {"dp_min": v["dp_min_stats"],
                                                "dp_max": v["dp_max_stats"]}
    if critical_pressure is not None:
        out["risk_fraction"] = void_risk(hist, line, critical_pressure)["fraction"]
        cm = critical_margin(hist, line, critical_pressure)
        out.update({k: v for k, v in cm.items() if not k.endswith("_per_angle")})
    if corners is not None and corner_radius is not None:
        out.update(_outside_corners(hist, line, corners, corner_radius))
        if critical_pressure is not None:
            flagged, _ = corner_mask(hist.x, corners, corner_radius)
            m = margin(hist, critical_pressure)[:, ~flagged]
            out["margin_min_outside_corners"] = float(m.min()) if m.size else None
    return out
