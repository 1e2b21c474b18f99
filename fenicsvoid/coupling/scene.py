# SPDX-License-Identifier: MIT
"""The multiscale chain on a macro flow: streamlines, fibres along them, bounds, risk (issue 6).

:func:`run_on_flow` takes any object with the macro-flow interface (the deposition solver's
``fenicsvoid.deposition.fields.MacroFlow`` or an analytic flow of
:mod:`fenicsvoid.coupling.analytic_flows`) and :class:`MultiscaleOptions`; the ``multiscale``
scene's :func:`run` solves the deposition flow of the case's ``[geometry]``, ``[fluid]``,
``[solver]`` and ``[free_surface]`` tables (as ``scene = "deposition"`` does), builds the options
from ``[multiscale]`` and calls it. Its summary holds the deposition results under
``deposition``; the fibre models take the macro flow's Newtonian viscosity.

Steps (spec 07 §2–4, §8):

1. Streamlines (:func:`fenicsvoid.coupling.streamlines.streamlines`, ``strict=False``): N flux
   seeds + ψc. A streamline that does not reach Γ5 (e.g. through a not yet converged free surface)
   is reported in the notes and left out of the fibre stage.
2. Effective domain (:func:`fenicsvoid.coupling.effective_domain.effective_domain`): C_I (Bay),
   θ_FT (orientation Newton), θ_s(m) (FEA) → m; or a given ``domain_factor``.
3. The Jeffery fast path on every streamline, every initial angle (the fast estimate), and the
   confined FEA path (domain factor m, R = m a/2) on every streamline that reaches Γ5
   (``fea_streamlines = "all"``; ``"features"``: ψ4, ψc (paper ψ10), ψ(N−3) (paper ψ18)), both
   over MPI sub-communicators (:func:`fenicsvoid.coupling.ensemble.fibre_ensemble`). A
   Newtonian melt runs the FEA by superposition; a shear-thinning one (``law``: the case's
   ``[fluid]``, the macro flow's own law) from the response table of
   :mod:`fenicsvoid.coupling.gnf_response` (outer-Newton solves on χ × γ̇ nodes, built once over
   the sub-communicators), and Jeffery's path with the local μ(γ̇_ψ). Each streamline's row
   carries Jeffery's error against the FEA (``jeffery_error``, ``jeffery_p_fibre_min``).
4. Bounds and risk (:mod:`fenicsvoid.coupling.pressure_bounds`).
5. Corner singularities (spec 07 §1.7): streamline nodes within ``corner_radius · D`` (D/20 by
   default) of a singular point (both lips and the contact point of the left free surface with
   the substrate; ``singular_points`` of :func:`run_on_flow`, or the flow's attribute of that
   name) are flagged. The summary keeps the minimum over all nodes (``global_p_fibre_min``) and
   adds the minimum over the unflagged nodes (``global_p_fibre_min_outside_corners``) and
   whether the global minimum is flagged (``global_min_in_corner``).

Lip refinement (spec 07 §1.7; ``scripts/bench_multiscale.py --lip-study``, Jeffery path, main
job): with h_corner = D/50, D/100, D/200 the largest macro shear rate grows 1476 → 2062 → 2475
1/s (the stick-slip singularity), but the edge streamlines pass the singular points at a fixed
distance (ψ22 63 µm from the right lip, ψ1 102 µm from the left lip and ≈ 35–40 µm from the
contact point), so the L sampled on them stays bounded (‖L‖ ≤ 580 1/s). Their minima, all
inside the D/20 disks, shrink in magnitude under refinement (ψ22 −1.845, −1.744, −1.698 MPa,
converging at about first order; ψ1, at the contact point, −1.83, −1.67, −1.48 MPa, not yet
converged); the global minimum outside the disks is −1.21, −1.26, −1.23 MPa (ψ22), converged to
≈ 3 %. The flagged values are thus mesh-dependent, not divergent; the unflagged ones are the
discretisation-independent result.

Comparison with the dissertation (spec 07 §4, Figs. 7.8–7.12), main job: Loc. 1 (window A) is
−0.06 … −0.18 MPa against the text's ≈ −0.5 MPa. Loc. 1 is set by the extension rate ε of the
contraction: a fibre aligned with a planar extension has the tip pressure −14 μ ε (Jeffery (B.6),
r_e = 6), so −0.5 MPa needs ε ≈ 44 1/s, while our 30° contraction from W_in = 5.08 mm carries
ε ≈ 12 1/s (wedge sink flow Q 4 sin²α/(2α D²)) → −0.14 MPa, as computed. The nozzle's internal
geometry and the planar model's flux are not in the text (spec 07 §1.2, §9); the text's value is
reproduced only with a ≈ 3.7× larger ε (e.g. the exit-speed-matched preset B carries 2.9× our
flux). Loc. 2 (window B) is −0.54 … −1.92 MPa against −0.8 (left edge) … −0.1 (right edge) in
the text: the magnitudes are of the text's order, but ours are strongest on the right-edge
streamline, which turns round the right lip at 63 µm (its minimum lies in the corner disk); the
text attributes its right-edge behaviour to the same corners only "a posteriori" (L4368).

Choices the spec leaves open:

* The per-streamline summary uses the FEA path where it was run (every streamline by default)
  and the Jeffery path elsewhere; ``model`` says which. ``global_p_fibre_min`` is over that set.
* The fibre domain factor m of a shear-thinning run is the Newtonian effective-domain chain's
  (Eqs. 7.7–7.9 are Newtonian fits; spec 07 §5 item 8 leaves the non-Newtonian m open).
* ``critical_pressure`` default 0 Pa (gauge) in :class:`MultiscaleOptions`; a case gives it, or
  the moisture model of :mod:`fenicsvoid.coupling.nucleation` computes it (``[multiscale]
  critical_pressure_model``). The margin ``p_tip − p_crit`` and the time spent below p_crit
  (per streamline, :func:`fenicsvoid.coupling.pressure_bounds.streamline_summary`) separate the
  streamlines where the fraction at risk does not.
* Figures (rank 0, :mod:`fenicsvoid.coupling.figures`): the streamlines over the flow (coloured
  by p_ψ), ΔP_min / ΔP_max bounds (mean, median, min–max band over angles) against arc length
  on the feature streamlines (as Figs. 7.8–7.12), and the margin map over the nozzle with the
  gap zoomed.
* Tables (SI, every header cell ``name [unit]``, :mod:`fenicsvoid.output`): the streamline
  samples in full in the compressed ``streamlines.npz`` (as text, every sample of a fine run
  can take tens of MB) and thinned to every k-th sample of each streamline, at most 20 000 rows, in
  ``streamlines.csv`` (k in the summary's notes; :func:`_write`); the feature streamlines'
  bounds in ``bounds_<paper>.csv``.
"""

import dataclasses
import math
import time

from mpi4py import MPI

import numpy as np

from fenicsvoid import output
from fenicsvoid import progress as run_progress
from fenicsvoid.coupling import effective_domain as ed
from fenicsvoid.coupling import ensemble, fibre_fem, frames, nucleation
from fenicsvoid.coupling import pressure_bounds as pb
from fenicsvoid.coupling import streamlines as sl

__all__ = ["MultiscaleOptions", "options_from_case", "run", "run_on_flow"]

UNITS = {"C_I": "", "domain_factor": "", "domain_factor_fit": "", "theta_FT": "rad",
         "global_p_fibre_min": "Pa", "global_min_streamline": "", "global_min_x": "m",
         "global_min_zone": "", "streamlines": "", "streamline_time": "s", "jeffery_time": "s",
         "fea_time": "s", "fea_dofs": "", "critical_pressure": "Pa", "risk_fraction": "",
         "corner_radius": "m", "corner_points": "m", "global_min_in_corner": "",
         "global_min_corner_distance": "m", "global_p_fibre_min_outside_corners": "Pa",
         "global_min_outside_corners_streamline": "", "global_min_outside_corners_x": "m",
         "global_min_outside_corners_zone": "", "corner_flagged_streamlines": "",
         "fea_streamlines": "", "fibre_fluid": "", "table_time": "s", "table_solves": "",
         "fea_tip_error": "chi rad, rate 1/s, p_min per μ(γ̇)γ̇, errors relative, time s",
         "jeffery_error_max": "", "jeffery_error_streamline": "",
         "global_margin_min": "Pa", "global_margin_min_streamline": "",
         "global_margin_min_outside_corners": "Pa", "time_below_critical_max": "s"}

STREAMLINE_UNITS = {"id": "", "t": "s", "x": "m", "y": "m", "u": "m/s", "v": "m/s", "p": "Pa",
                    "gamma_dot": "1/s", "xi": "", "s": "m"}
"""Units of ``streamlines.npz`` and ``streamlines.csv``: streamline id (0 = ψc), time along it,
position, velocity, pressure p_ψ, γ̇ = sqrt(2 D:D), flow type ξ and arc length
(:class:`fenicsvoid.coupling.streamlines.Streamline`)."""

BOUNDS_UNITS = {"t": "s", "s": "m", "x": "m", "y": "m", "p_stream": "Pa",
                "dp_min_mean": "Pa", "dp_min_median": "Pa", "dp_min_min": "Pa",
                "dp_max_max": "Pa", "dp_max_mean": "Pa"}
"""Units of ``bounds_<paper>.csv``: the fibre nodes of a feature streamline, p_ψ and the bounds
ΔP = p − p_ψ over the initial angles (spec 07 §2.6)."""

CSV_ROWS = 20_000
"""Most rows of ``streamlines.csv``; the full table is ``streamlines.npz``."""


def csv_stride(lengths, rows=CSV_ROWS):
    """The smallest k for which every k-th sample of each streamline, and its last, fit in rows.

    Args:
        lengths: number of samples of each streamline.
        rows: most rows of the thinned table.

    Returns:
        k ≥ 1 (1: every sample).
    """
    lengths = [int(n) for n in lengths if n > 0]
    if not lengths:
        return 1

    def count(k):
        return sum(len(_thinned(n, k)) for n in lengths)

    k = max(1, math.ceil(sum(lengths) / rows))
    while count(k) > rows and k < max(lengths):
        k += 1
    return k


def _thinned(n, k):
    """Indices 0, k, 2k, … of n samples, and the last one."""
    return np.unique(np.r_[np.arange(0, n, k), n - 1])


@dataclasses.dataclass(frozen=True)
class MultiscaleOptions:
    """Options of :func:`run_on_flow` (defaults: spec 07 §2, §3, §9.5).

    Attributes:
        n_streamlines: N flux seeds (22).
        initial_angles: number of θ0 in [−π/2, π/2] (13).
        viscosity: Newtonian μ of the fibre models, Pa·s (817).
        domain_factor: the dissertation's m; None = computed by the effective-domain chain.
        volume_fraction, aspect_ratio, semi_major: fibre ϑ_f, r_e, a (m).
        feature_fea: run the Newtonian FEA path on the feature streamlines.
        fea_sizes: FEA mesh sizes (units of b).
        capillary_width: D (m) for window A of Loc. 1 and the corner disks.
        corner_radius: radius of the corner disks around the singular points, in units of D
            (spec 07 §1.7; 1/20).
        critical_pressure: p_c (Pa, gauge) of the void-nucleation risk.
        rtol: streamline integration tolerance.
        fea_streamlines: ``"all"`` (the FEA path on every streamline that reaches Γ5) or
            ``"features"`` (ψ4, ψc, ψ(N−3) only); ignored without ``feature_fea``.
        law: viscosity law of the fibre models (:mod:`fenicsvoid.rheology`); None: Newtonian
            ``viscosity``. A shear-thinning law runs the FEA path from the response table of
            :mod:`fenicsvoid.coupling.gnf_response` and Jeffery's path with the local μ(γ̇_ψ).
        table_angles: χ nodes of that table on [0, π/2].
        tip_error_estimate: estimate the FEA path's tip-pressure discretisation error at its
            strongest suction (:func:`fenicsvoid.coupling.ensemble.tip_error`) and give each
            streamline's ``dp_min_error``.
    """

    n_streamlines: int = 22
    initial_angles: int = 13
    viscosity: float = 817.0
    domain_factor: float | None = None
    volume_fraction: float = 0.084
    aspect_ratio: float = 6.0
    semi_major: float = 42e-6
    feature_fea: bool = True
    fea_sizes: object = fibre_fem.DEFAULT_SIZES
    capillary_width: float = 3.17e-3
    critical_pressure: float = 0.0
    rtol: float = 1e-8
    corner_radius: float = 0.05
    fea_streamlines: str = "all"
    law: object = None
    table_angles: int = 33
    tip_error_estimate: bool = False

    def __post_init__(self):
        if not (isinstance(self.n_streamlines, int) and self.n_streamlines >= 4):
            raise ValueError(f"n_streamlines: expected an integer ≥ 4 (ψ4 is a feature), found "
                             f"{self.n_streamlines!r}")
        if not (isinstance(self.initial_angles, int) and self.initial_angles >= 1):
            raise ValueError(f"initial_angles: expected a positive integer, found "
                             f"{self.initial_angles!r}")
        if not self.viscosity > 0:
            raise ValueError(f"viscosity: expected a positive viscosity (Pa·s), found "
                             f"{self.viscosity!r}")
        if not self.corner_radius >= 0:
            raise ValueError(f"corner_radius: expected a non-negative fraction of D, found "
                             f"{self.corner_radius!r}")
        if self.fea_streamlines not in ("all", "features"):
            raise ValueError(f"fea_streamlines: expected 'all' or 'features', found "
                             f"{self.fea_streamlines!r}")
        if not (isinstance(self.table_angles, int) and self.table_angles >= 5):
            raise ValueError(f"table_angles: expected an integer ≥ 5, found "
                             f"{self.table_angles!r}")
        if self.domain_factor is not None and not self.domain_factor > 2:
            raise ValueError(f"domain_factor: expected m > 2 (R = m a/2 > a), found "
                             f"{self.domain_factor!r}")


def _progress(comm, message):
    """A progress line of the multiscale scene (the ``fenicsvoid`` logger; rank 0 prints)."""
    run_progress.log.info("multiscale: %s", message)


def run_on_flow(flow, comm, options=MultiscaleOptions(), *, progress=True,
                singular_points=None):
    """Streamlines, fibres, bounds and risk on a macro flow (collective over ``comm``).

    Args:
        flow: macro flow (interface of :mod:`fenicsvoid.coupling.analytic_flows`).
        comm: communicator of the fibre ensemble (the flow's own for the streamlines).
        options: :class:`MultiscaleOptions`.
        progress: print progress lines on rank 0.
        singular_points: (k, 2) corner singularities (m), default ``flow.singular_points`` if
            the flow has it, else none (nothing flagged).

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: no streamline reached the exit, or a solver failure (on every rank).
    """
    say = (lambda m: _progress(comm, m)) if progress else (lambda m: None)
    o = options
    notes = []
    start = time.perf_counter()
    with run_progress.stage("streamlines"):
        lines = sl.streamlines(flow, o.n_streamlines, rtol=o.rtol, strict=False)
    t_sl = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
    bad = [f"{ln.label}: {ln.status} at x = {ln.x[-1].tolist()}" for ln in lines
           if ln.status != "exit"]
    if bad:
        notes.append("streamlines that did not reach the exit (left out of the fibre stage): "
                     + "; ".join(bad))
    done = [ln for ln in lines if ln.status == "exit"]
    if not done:
        raise RuntimeError(f"no streamline reached the exit x = {flow.exit_x}: {bad}")
    samples = [len(ln.t) for ln in done]
    stride = csv_stride(samples)
    notes.append(f"streamlines.npz holds all {sum(samples)} samples of the {len(done)} "
                 f"streamlines that reach the exit; streamlines.csv "
                 + ("all of them" if stride == 1 else
                    f"one sample in {stride} of each streamline and its last")
                 + f" ({sum(len(_thinned(n, stride)) for n in samples)} rows, at most "
                 f"{CSV_ROWS})")
    say(f"{len(lines)} streamlines in {t_sl:.2f} s ({len(done)} reach Γ5)")

    C_I = ed.interaction_coefficient(o.volume_fraction, o.aspect_ratio)
    chain = None
    if o.domain_factor is None:
        with run_progress.stage("effective domain"):
            chain = ed.effective_domain(comm, volume_fraction=o.volume_fraction,
                                        aspect_ratio=o.aspect_ratio, sizes=o.fea_sizes)
        m = chain["domain_factor"]
        say(f"effective domain: C_I = {C_I:.5f}, m = {m:.3f} (Eq. 7.9: "
            f"{chain['domain_factor_fit']:.3f})")
    else:
        m = float(o.domain_factor)
        notes.append(f"domain factor m = {m} given (not computed)")
    theta0 = frames.default_initial_angles(o.initial_angles)
    shear_thinning = o.law is not None and not o.law.newtonian
    with run_progress.stage("Jeffery path"):
        jef, t_j = ensemble.fibre_ensemble(done, comm, viscosity=o.law if shear_thinning
                                           else o.viscosity, theta0=theta0,
                                           aspect_ratio=o.aspect_ratio,
                                           semi_major=o.semi_major)
    say(f"Jeffery path: {len(done)} streamlines × {len(theta0)} angles in {t_j:.2f} s")
    feature = sl.feature_labels(o.n_streamlines)
    chosen = {ln.label: h for ln, h in zip(done, jef, strict=True)}
    fea_hist, t_f, dofs, table, t_table, tip = {}, 0.0, None, None, 0.0, None
    if o.feature_fea:
        if o.fea_streamlines == "all":
            wanted = set(chosen)
        else:
            wanted = {lab for lab in feature.values() if lab in chosen}
        radius_factor = ed.RADIUS_PER_DOMAIN_FACTOR * m
        common = {"theta0": theta0, "aspect_ratio": o.aspect_ratio, "semi_major": o.semi_major,
                  "radius_factor": radius_factor, "sizes": o.fea_sizes, "labels": wanted}
        if shear_thinning:
            with run_progress.stage("shear-thinning fibre response"):
                table, t_table = ensemble.response_table(
                    [ln for ln in done if ln.label in wanted], comm, o.law,
                    angles=o.table_angles, aspect_ratio=o.aspect_ratio,
                    semi_major=o.semi_major, radius_factor=radius_factor, sizes=o.fea_sizes)
            say(f"shear-thinning fibre response: {table.solves} outer-Newton solves "
                f"({len(table.rates)} rates × {len(table.chi)} angles, "
                f"{table.snes_iterations} SNES iterations) in {t_table:.1f} s")
            with run_progress.stage("FEA path"):
                fea, t_f = ensemble.fibre_ensemble(done, comm, fidelity="fea_gnf_table",
                                                   table=table, **common)
            dofs = None
        else:
            with run_progress.stage("FEA path"):
                fea, t_f = ensemble.fibre_ensemble(done, comm, fidelity="fea",
                                                   viscosity=o.viscosity, **common)
            dofs = fea[0].info["dofs"] if fea else None
        fea_hist = {h.label: h for h in fea}
        chosen.update(fea_hist)
        if o.tip_error_estimate:
            with run_progress.stage("FEA tip error"):
                tip = ensemble.tip_error(comm, o.law if shear_thinning else None,
                                         table=table, aspect_ratio=o.aspect_ratio,
                                         semi_major=o.semi_major, radius_factor=radius_factor,
                                         sizes=o.fea_sizes, angles=o.table_angles)
            order = "—" if tip["order"] is None else f"{tip['order']:.2f}"
            say(f"FEA tip error at the strongest suction (χ = {tip['chi']:.3f}): "
                f"{100 * tip['relative_error']:.2f} % (order {order}, {tip['time']:.1f} s)")
        say(f"FEA path (m = {m:.3f}): {len(wanted)} streamlines × {len(theta0)} angles in "
            f"{t_f:.2f} s")
    by_label = {ln.label: ln for ln in done}
    if singular_points is None:
        singular_points = getattr(flow, "singular_points", ())
    corners = np.asarray(singular_points, dtype=float).reshape(-1, 2)
    radius = o.corner_radius * o.capillary_width
    rows = [pb.streamline_summary(chosen[ln.label], ln, capillary_width=o.capillary_width,
                                  critical_pressure=o.critical_pressure, corners=corners,
                                  corner_radius=radius) for ln in done]
    jef_by = {h.label: h for h in jef}
    for row in rows:
        _jeffery_error(row, jef_by[row["label"]], fea_hist.get(row["label"]))
        row["dp_min_error"] = None
        if tip is not None and row["label"] in fea_hist and row["dp_min"]["min"] is not None:
            row["dp_min_error"] = tip["relative_error"] * abs(row["dp_min"]["min"])
    k = int(np.argmin([r["p_fibre_min"] for r in rows]))
    outside = [r["p_fibre_min_outside_corners"] for r in rows]
    q = int(np.argmin([math.inf if v is None else v for v in outside]))
    risk = [r["risk_fraction"] for r in rows]
    results = {
        "C_I": C_I, "domain_factor": m,
        "domain_factor_fit": float(ed.domain_factor_fit(C_I)),
        "theta_FT": None if chain is None else chain["theta_FT"],
        "global_p_fibre_min": rows[k]["p_fibre_min"], "global_min_streamline": rows[k]["label"],
        "global_min_x": rows[k]["x_at_min"], "global_min_zone": rows[k]["zone_at_min"],
        "streamlines": rows, "streamline_time": t_sl, "jeffery_time": t_j, "fea_time": t_f,
        "fea_dofs": dofs, "critical_pressure": o.critical_pressure,
        "risk_fraction": float(np.mean(risk)),
        "corner_radius": radius, "corner_points": corners.tolist(),
        "global_min_in_corner": rows[k]["min_in_corner"],
        "global_min_corner_distance": rows[k]["corner_distance_at_min"],
        "global_p_fibre_min_outside_corners": outside[q],
        "global_min_outside_corners_streamline": rows[q]["label"],
        "global_min_outside_corners_x": rows[q]["x_at_min_outside_corners"],
        "global_min_outside_corners_zone": rows[q]["zone_at_min_outside_corners"],
        "corner_flagged_streamlines": [r["label"] for r in rows if r["min_in_corner"]],
        "fea_streamlines": sorted(fea_hist, key=lambda lab: [ln.label for ln in done].index(
            lab)),
        "fibre_fluid": _fluid_name(o.law, o.viscosity),
        "table_time": t_table, "table_solves": None if table is None else table.solves,
        "fea_tip_error": tip,
    }
    errs = [(r["jeffery_error"], r["label"]) for r in rows if r.get("jeffery_error") is not None]
    worst = max(errs) if errs else (None, None)
    results["jeffery_error_max"], results["jeffery_error_streamline"] = worst
    margins = [(r["margin_min"], r["label"]) for r in rows if r.get("margin_min") is not None]
    if margins:
        results["global_margin_min"], results["global_margin_min_streamline"] = min(margins)
        out_m = [r["margin_min_outside_corners"] for r in rows
                 if r.get("margin_min_outside_corners") is not None]
        results["global_margin_min_outside_corners"] = min(out_m) if out_m else None
        results["time_below_critical_max"] = max(r["time_below_critical_max"] for r in rows)
    figure = {"lines": done, "jeffery": jef, "fea": fea_hist, "feature": feature,
              "by_label": by_label, "critical_pressure": o.critical_pressure,
              "capillary_width": o.capillary_width, "histories": chosen,
              "csv_stride": stride}
    return output.Result(results, {k: UNITS[k] for k in results}, notes, {"figure": figure},
                         _write)


def _jeffery_error(row, jef, fea):
    """Add the Jeffery fast path's error against the FEA path to a streamline's row.

    ``jeffery_p_fibre_min`` (Pa): Jeffery's overall minimum on that streamline;
    ``jeffery_error``: ``max_θ0 |ΔP_min,J − ΔP_min,FEA| / max_θ0 |ΔP_min,FEA|`` over the
    per-angle overall minima of ΔP = p − p_ψ (None where the FEA did not run);
    ``jeffery_angle_error`` (rad): the largest difference of the final orientations.
    """
    row["jeffery_p_fibre_min"] = float(jef.p_min.min())
    row["jeffery_error"] = row["jeffery_angle_error"] = None
    if fea is None:
        return
    dj, df = jef.dp_min.min(axis=1), fea.dp_min.min(axis=1)
    row["jeffery_error"] = float(np.max(np.abs(dj - df)) / max(np.max(np.abs(df)), 1e-300))
    row["jeffery_angle_error"] = float(np.max(np.abs(frames.fold(jef.theta[:, -1]
                                                                  - fea.theta[:, -1]))))


def _fluid_name(law, viscosity):
    if law is None or law.newtonian:
        mu = viscosity if law is None else float(law.viscosity(1.0))
        return f"newtonian (μ = {mu:g} Pa·s)"
    n = getattr(law, "power_index", None)
    return f"{type(law).__name__}" + ("" if n is None else f" (n = {n:g})")


def options_from_case(case):
    """:class:`MultiscaleOptions` from a case's ``[multiscale]``, ``[fluid]`` and ``[geometry]``."""
    m = case.multiscale
    law = case.fluid.law(10.0 * case.geometry.inlet_speed / case.geometry.inlet_width)
    viscosity = float(law.viscosity(6.0 * case.geometry.inlet_speed * case.geometry.inlet_width
                                    / case.geometry.capillary_width ** 2))
    return MultiscaleOptions(
        n_streamlines=m.n_streamlines, initial_angles=m.initial_angles,
        viscosity=viscosity, law=None if law.newtonian else law,
        fea_streamlines=m.fea_streamlines, table_angles=m.table_angles,
        tip_error_estimate=m.tip_error_estimate,
        domain_factor=m.domain_factor if m.domain_factor > 0 else None,
        volume_fraction=m.volume_fraction, aspect_ratio=m.aspect_ratio,
        semi_major=m.semi_major, feature_fea=m.feature_fea,
        capillary_width=case.geometry.capillary_width,
        critical_pressure=nucleation.critical_pressure(m), rtol=m.rtol,
        corner_radius=getattr(m, "corner_radius", 0.05))


def run(case, comm):
    """Run a ``scene = "multiscale"`` case (collective over ``comm``; rank 0 writes).

    The macro flow is solved first (free surface included), then :func:`run_on_flow`.

    Returns:
        :class:`Result` with the deposition results under ``deposition``.

    Raises:
        RuntimeError: a macro solver, free-surface or fibre-model failure, on every rank.
    """
    from fenicsvoid.deposition import scene as deposition

    start = time.perf_counter()
    with run_progress.stage("macro flow"):
        solution = deposition.solve(case, comm)
        macro = deposition.summary_results(case, solution)
    t_macro = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
    _progress(comm, f"macro flow: {macro['dofs']} dofs, {macro['free_surface_iterations']} "
                    f"free-surface iterations, bead height {macro['bead_height'] * 1e3:.4f} mm, "
                    f"{t_macro:.1f} s")
    result = run_on_flow(deposition.macro_flow(solution), comm, options_from_case(case),
                         singular_points=singular_points(solution))
    result.results["deposition"] = macro
    result.results["macro_time"] = t_macro
    result.data["compare_with"] = case.multiscale.compare_with
    result.units["deposition"] = "units as in the deposition scene (SI)"
    result.units["macro_time"] = "s"
    if macro["kinematic_residual_below_tolerance"] is False:
        result.notes.append(f"macro free surface: kinematic residual (RMS over all vertices) "
                            f"{macro['kinematic_residual']:.3g} above its tolerance at the fixed "
                            "point of the surface iteration (see the deposition scene)")
    if macro.get("kinematic_residual_max_outside_corners") is not None:
        met = macro["kinematic_residual_outside_corners_below_tolerance"]
        result.notes.append(f"macro free surface outside the corner disks: max |u·n|/|u| "
                            f"{macro['kinematic_residual_max_outside_corners']:.3g} "
                            f"({'within' if met else 'above'} the spec's tolerance), RMS "
                            f"{macro['kinematic_residual_outside_corners']:.3g}")
    result.results = output._plain(result.results)
    return result


def singular_points(solution):
    """The corner singularities (k, 2) of a solved deposition flow, m (spec 07 §1.7).

    Both lips (stick-slip corners) and the contact point of the left free surface with the
    substrate (moving contact line).
    """
    g = solution.nozzle
    lips = np.asarray(g.lips, dtype=float).reshape(-1, 2)
    contact = np.asarray(solution.surfaces[1].points[-1:], dtype=float)
    return np.vstack([lips, contact]) * 1e-3


def _write(folder, result):
    """Streamline tables, feature-bound CSVs, figures and ``report.md`` (rank 0).

    ``streamlines.npz`` (:meth:`fenicsvoid.output.ResultsFolder.write_npz`) holds every sample
    of every streamline that reaches the exit, one array per column of
    :data:`STREAMLINE_UNITS` and their units. ``streamlines.csv`` has the same columns for
    every k-th sample of each streamline and its last one, with k the smallest stride that
    keeps it within :data:`CSV_ROWS` rows (:func:`csv_stride`; the summary's notes give k):
    enough to plot, small enough to open. ``bounds_<paper>.csv``: :data:`BOUNDS_UNITS`.
    ``streamlines.vtu`` holds the same samples as polylines for ParaView
    (:func:`write_streamlines_vtu`).
    """
    f = result.data["figure"]
    cols = {k: [] for k in STREAMLINE_UNITS}
    keep = {k: [] for k in STREAMLINE_UNITS}
    stride = f.get("csv_stride") or csv_stride([len(ln.t) for ln in f["lines"]])
    for ln in f["lines"]:
        idx = _thinned(len(ln.t), stride)
        for key, val in (("id", np.full(len(ln.t), ln.id)), ("t", ln.t), ("x", ln.x[:, 0]),
                         ("y", ln.x[:, 1]), ("u", ln.u[:, 0]), ("v", ln.u[:, 1]),
                         ("p", ln.p), ("gamma_dot", ln.gamma_dot), ("xi", ln.xi),
                         ("s", ln.s)):
            cols[key].append(val)
            keep[key].append(np.asarray(val)[idx])
    folder.write_npz("streamlines.npz", {k: np.concatenate(v) for k, v in cols.items()},
                     STREAMLINE_UNITS)
    folder.write_csv("streamlines.csv", {k: np.concatenate(v) for k, v in keep.items()},
                     STREAMLINE_UNITS)
    write_streamlines_vtu(folder.file("streamlines.vtu"),
                          {k: np.concatenate(v) for k, v in cols.items()})
    for paper, label in f["feature"].items():
        hist = f["fea"].get(label) or next((h for h in f["jeffery"] if h.label == label),
                                           None)
        if hist is None:
            continue
        ln = f["by_label"][label]
        s = ln.s[hist.index]
        folder.write_csv(f"bounds_{paper}.csv", {
            "t": hist.t, "s": s, "x": hist.x[:, 0], "y": hist.x[:, 1],
            "p_stream": hist.p_stream,
            "dp_min_mean": hist.dp_min.mean(axis=0),
            "dp_min_median": np.median(hist.dp_min, axis=0),
            "dp_min_min": hist.dp_min.min(axis=0), "dp_max_max": hist.dp_max.max(axis=0),
            "dp_max_mean": hist.dp_max.mean(axis=0)}, BOUNDS_UNITS)
    from fenicsvoid.coupling import figures

    figures.write_figures(folder, result)
    _report(folder, result)

def write_streamlines_vtu(path, columns):
    """Streamlines as polylines for ParaView: a VTK unstructured grid of line segments.

    Points at (x, y, 0) m; one segment between consecutive samples of the same streamline
    (``id``), none across streamlines; every column of :data:`STREAMLINE_UNITS` as point data
    (SI, the units of the table), ``id`` included so that ParaView can colour or threshold by
    streamline.

    Args:
        path: the ``.vtu`` file.
        columns: the full streamline table (column → array, in streamline order).
    """
    import meshio

    ids = np.asarray(columns["id"])
    n = ids.size
    points = np.column_stack([columns["x"], columns["y"], np.zeros(n)])
    k = np.flatnonzero(ids[1:] == ids[:-1])
    segments = np.column_stack([k, k + 1]).astype(np.int64)
    data = {name: np.asarray(columns[name], dtype=float) for name in STREAMLINE_UNITS}
    meshio.write(str(path), meshio.Mesh(points, [("line", segments)], point_data=data),
                 file_format="vtu")


def _corner_lines(result):
    r = result.results
    if not r.get("corner_points"):
        return []
    out = r["global_p_fibre_min_outside_corners"]
    flagged = r["corner_flagged_streamlines"]
    return [f"- corner disks (spec 07 §1.7): radius {r['corner_radius'] * 1e3:.4f} mm around "
            f"{len(r['corner_points'])} singular points (lips, contact point); the global "
            f"minimum is {'inside' if r['global_min_in_corner'] else 'outside'} a disk "
            f"({r['global_min_corner_distance'] * 1e3:.4f} mm from the nearest point)",
            "- global minimum without the flagged nodes: "
            + ("—" if out is None else
               f"{out * 1e-6:.3f} MPa on {r['global_min_outside_corners_streamline']} at "
               f"x = {np.round(r['global_min_outside_corners_x'], 6).tolist()} m "
               f"({r['global_min_outside_corners_zone']})"),
            "- streamlines whose minimum lies in a corner disk: "
            + (", ".join(flagged) if flagged else "none")]

def _tip_lines(r):
    tip = r.get("fea_tip_error")
    if not tip:
        return []
    order = "no asymptotic order" if tip["order"] is None else f"order {tip['order']:.2f}"
    return [f"- FEA tip pressure at its strongest suction (χ = {tip['chi']:.3f} rad): estimated "
            f"discretisation error {100 * tip['relative_error']:.2f} % ({order}; tip zone "
            f"refined 2× and 4×, {tip['dofs']} dofs); each row's `dp_min_error` applies it"]


def _margin_lines(r):
    if r.get("global_margin_min") is None:
        return []
    return [f"- smallest margin p_tip − p_crit {r['global_margin_min'] * 1e-6:.3f} MPa on "
            f"{r['global_margin_min_streamline']} (outside the corner disks "
            f"{_fmt(r.get('global_margin_min_outside_corners'), 1e-6)} MPa); longest time "
            f"below p_crit {r['time_below_critical_max'] * 1e3:.1f} ms"]


def _report(folder, result):
    r = result.results
    lines = ["# Multiscale fibre pressure along nozzle streamlines", "",
             f"- C_I = {r['C_I']:.5f}, domain factor m = {r['domain_factor']:.3f} "
             f"(Eq. 7.9: {r['domain_factor_fit']:.3f})",
             f"- global fibre-surface minimum {r['global_p_fibre_min'] * 1e-6:.3f} MPa on "
             f"{r['global_min_streamline']} at x = {np.round(r['global_min_x'], 6).tolist()}"
             f" m ({r['global_min_zone']})",
             f"- mean risk fraction (p_tip < {r['critical_pressure']:g} Pa): "
             f"{r['risk_fraction']:.3f}",
             f"- fibre model: FEA on {len(r['fea_streamlines'])} of {len(r['streamlines'])} "
             f"streamlines, {r['fibre_fluid']}; Jeffery's fast path differs from it by at most "
             f"{_fmt(r['jeffery_error_max'], 100.0)} % ({r['jeffery_error_streamline']})",
             *_tip_lines(r),
             *_margin_lines(r),
             *_corner_lines(result), "",
             "| streamline | model | residence (s) | p_min (MPa) | zone | in corner | p_min "
             "outside corners (MPa) | Loc.1 ΔP_min mean (MPa) | Loc.2 ΔP_min mean (MPa) | "
             "margin min (MPa) | time below p_crit (ms) | Jeffery p_min (MPa) | Jeffery error "
             "(%) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in r["streamlines"]:
        def mean(loc, row=row):
            v = row.get(loc)
            return "—" if v is None else f"{v['dp_min']['mean'] * 1e-6:.3f}"
        flag = row.get("min_in_corner")
        out = row.get("p_fibre_min_outside_corners")
        lines.append(f"| {row['label']} | {row['model']} | {row['residence_time']:.3f} | "
                     f"{row['p_fibre_min'] * 1e-6:.3f} | {row['zone_at_min']} | "
                     f"{'—' if flag is None else ('yes' if flag else 'no')} | "
                     f"{'—' if out is None else f'{out * 1e-6:.3f}'} | "
                     f"{mean('loc1')} | {mean('loc2')} | {_fmt(row.get('margin_min'), 1e-6)} | "
                     f"{_fmt(row.get('time_below_critical'), 1e3)} | "
                     f"{_fmt(row.get('jeffery_p_fibre_min'), 1e-6)} | "
                     f"{_fmt(row.get('jeffery_error'), 100.0)} |")
    lines += _comparison(folder, result)
    lines += _dissertation(result)
    lines += ["", "![streamlines](streamlines.png)", "",
              "![pressure bounds](pressure_bounds.png)", "", "![risk](risk_map.png)", ""]
    lines += [f"- note: {n}" for n in result.notes]
    folder.file("report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


COMPARED = (("global_p_fibre_min", "global fibre-surface minimum", 1e-6, "MPa"),
            ("global_p_fibre_min_outside_corners", "minimum outside the corner disks", 1e-6,
             "MPa"),
            ("global_margin_min", "smallest margin p_tip − p_crit", 1e-6, "MPa"),
            ("time_below_critical_max", "longest time below p_crit", 1e3, "ms"),
            ("jeffery_error_max", "largest Jeffery error against the FEA", 100.0, "%"),
            ("risk_fraction", "mean risk fraction", 1.0, ""))
"""Headline results set side by side with the ``compare_with`` run: key, label, scale, unit."""


def _sibling(folder, name):
    """The summary of the results folder ``name`` beside this one, or None (not run yet)."""
    import json

    if not name:
        return None
    other = folder.destination.parent / name
    try:
        doc = json.loads((other / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("scene") == "multiscale" else None


def _fmt(value, scale):
    return "—" if value is None else f"{value * scale:.4g}"


def _comparison(folder, result):
    """Both fluids side by side when the ``compare_with`` run's summary exists (issue 16)."""
    name = result.data.get("compare_with")
    other = _sibling(folder, name)
    if other is None:
        return ["", f"(No results of `{name}` beside this folder: run that case with the same "
                "parent folder to see both fluids side by side.)" if name else ""]
    r = result.results
    head = ["", f"## This run and `{name}`", "",
            f"| result | this run: {r.get('fibre_fluid', '')} | {name}: "
            f"{other.get('fibre_fluid', '')} |", "|---|---|---|"]
    rows = [f"| {label}{f' ({unit})' if unit else ''} | {_fmt(r.get(k), sc)} | "
            f"{_fmt(other.get(k), sc)} |" for k, label, sc, unit in COMPARED]
    mine = {row["label"]: row for row in r["streamlines"]}
    theirs = {row["label"]: row for row in other.get("streamlines", [])}
    per = ["", "| streamline | p_min here (MPa) | p_min there (MPa) | margin here (MPa) | "
           "margin there (MPa) |", "|---|---|---|---|---|"]
    for label, row in mine.items():
        o = theirs.get(label, {})
        per.append(f"| {label} | {_fmt(row.get('p_fibre_min'), 1e-6)} | "
                   f"{_fmt(o.get('p_fibre_min'), 1e-6)} | {_fmt(row.get('margin_min'), 1e-6)} | "
                   f"{_fmt(o.get('margin_min'), 1e-6)} |")
    return head + rows + per


def _dissertation(result):
    """The dissertation's Chapter 7 statements beside ours (spec 07 §4), with the reasons."""
    rows = {row["label"]: row for row in result.results["streamlines"]}

    def loc(label, key):
        v = rows.get(label, {}).get(key)
        return None if v is None else v["dp_min"]["mean"]

    labels = [row["label"] for row in result.results["streamlines"] if row["label"] != "psi_c"]
    loc1 = [loc(lab, "loc1") for lab in labels]
    loc1 = [v for v in loc1 if v is not None]
    left, right = (loc(labels[0], "loc2"), loc(labels[-1], "loc2")) if labels else (None, None)
    c = rows.get("psi_c", {})
    return ["", "## Beside the dissertation (Chapter 7, spec 07 §4)", "",
            "| statement (L4408–L4444) | dissertation | here |", "|---|---|---|",
            "| Loc. 1 mean ΔP_min, across streamlines | ≈ −0.5 MPa, nearly uniform | "
            + ("—" if not loc1 else f"{min(loc1) * 1e-6:.3f} … {max(loc1) * 1e-6:.3f} MPa")
            + " |",
            f"| Loc. 2 mean ΔP_min, left edge → right edge | −0.8 → −0.1 MPa | "
            f"{_fmt(left, 1e-6)} → {_fmt(right, 1e-6)} MPa |",
            f"| centre streamline (ψ10 ↔ ψc) minimum | ≈ −0.4 MPa | "
            f"{_fmt(c.get('p_fibre_min'), 1e-6)} MPa |", "",
            "Why they differ: the nozzle's internal geometry is not in the dissertation (its "
            "Fig. 3.1/7.1a are missing); ours is the stated stand-in of spec 07 §9.5 (30° "
            "contraction from W_in = 5.08 mm), whose contraction carries an extension rate "
            "≈ 3.7× smaller than the one that gives −0.5 MPa at Loc. 1 (see the scene's module "
            "documentation). The domain factor m is read as 2R/a (the measured erratum of spec "
            "07 §5 item 10), so the confined FEA uses R = m a/2. The edges of Loc. 2 pass the "
            "lips and the contact point, singular points whose values are mesh-dependent (spec "
            "07 §1.7): the corner columns above flag them."]
