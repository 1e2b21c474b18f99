# SPDX-License-Identifier: MIT
"""The ``scene = "orientation"`` driver: steady orientation tensor by Newton, optional transient.

A fibre-orientation model (spec 06 §2) with a closure (spec 06 §3) in a homogeneous flow, or in
one flow per material point read from ``[flow] L_file`` (an (N, 3, 3) .npy): the steady state
``F(a) = 0`` by the batched Newton solver of :mod:`fenicsvoid.orientation.newton`, and with
``transient = true`` the history ``a(t)`` from the initial tensor by
:mod:`fenicsvoid.orientation.transient`, approaching the Newton value.

Choices the spec leaves open (recorded here):

* **Frame.** Flows come from :mod:`fenicsvoid.kinematics` and are computed in the dissertation
  frame (shear ``v3 = γ̇X2``: flow axis X3, gradient axis X2). ``[flow] frame = "field"`` takes
  the custom L, the ``L_file`` gradients and the initial tensor in the field frame
  (``v1 = γ̇ x2``, fiberoripy's) and reports ``a_steady``, ``principal_direction``, ``a_mean``,
  ``a_steady.npy``, ``points.csv`` and the history in it (:func:`fenicsvoid.kinematics.to_frame`:
  exact); summary.json names the frame (``frame``). ``angle_in_plane`` is the angle of the
  principal direction (eigenvector of the largest eigenvalue) in the flow–gradient plane,
  measured from the flow axis towards the gradient axis (``atan2(p2, p3)`` in the dissertation
  frame, ``atan2(p2, p1)`` in the field frame), folded into (−π/2, π/2] (the sign of an
  eigenvector is arbitrary). It is the θ of spec 07 §3 / Eq. 7.8. ``principal_direction`` has
  the sign that makes its largest component positive.
* **Traceless L.** TA/STA and an ``L_file`` whose gradients are not trace-free (e.g. a
  discretised, weakly incompressible field) are made deviatoric, ``L − (tr L/3)I`` (spec 06 §9
  A2); the summary notes it, with the largest relative trace of the file. STA is then SS, and
  TA is L = 0, where every tensor is steady (the initial one is returned). The model's γ̇ and
  ``shear_rate_c`` are those of the deviatoric L (this scene has no pressure to normalise).
* **Planar** (``dimension = 2``): the model sees the in-plane deviator of L in the (X2, X3)
  plane (:func:`fenicsvoid.kinematics.in_plane_gradient`); ``a_steady`` is reported as 3×3 with
  a zero X1 row and column.
* **Initial state.** ``"isotropic"`` is I/3 (planar I/2 in the plane); the Newton solver moves
  a degenerate guess off its degeneracy by 1e-6 and, for failed points, retries from its
  alternative guesses (the summary says which guess succeeded).
* **A field (``L_file``).** ``a_steady.npy`` holds the (N, 3, 3) steady tensors and
  ``points.csv`` one row per point (a_ij, eigenvalues, angle, iterations, residual, status code
  of :data:`fenicsvoid.orientation.newton.STATUSES`, growth rate). summary.json holds the keys
  of point 0 (``a_steady``, ``eigenvalues``, ``principal_direction``, ``angle_in_plane``) and
  statistics: ``converged`` (all points), ``n_points``, ``n_converged``, ``newton_iterations``
  and ``residual_norm`` (maxima over points), ``a_mean``, ``angle_in_plane_min/max``,
  ``status_counts`` and ``failures`` (up to 20 failed points with their reasons). The transient
  (if asked) is that of point 0.
* **Failure.** A point that does not converge is reported (``converged = false`` with the
  reason) rather than raised, so that a field with a few hard points still gives its results;
  a single-flow case whose point fails raises RuntimeError with the reason (no result folder).
* **Transient** ``t_end = 0``: DOP853 until the steady-state event or ``10⁴/γ̇``; the history
  is written at the integrator's own steps (``dt > 0``: every RK4 step).
* The numpy computation runs on rank 0 and the result is broadcast (DESIGN.md, MPI).
"""

import math

import numpy as np

from fenicsvoid import kinematics, output, progress
from fenicsvoid.case_tables import TRACE_TOLERANCE
from fenicsvoid.orientation import figures, newton, transient
from fenicsvoid.orientation.case import load_gradient_file

UNITS = {
    "a_steady": "", "eigenvalues": "", "principal_direction": "", "angle_in_plane": "rad",
    "newton_iterations": "", "residual_norm": "1/s", "converged": "", "status": "",
    "initial_guess_used": "", "growth_rate": "1/s", "fd_fallback": "", "model": "",
    "closure": "", "shape_factor": "", "dimension": "", "shear_rate_c": "1/s", "reason": "",
    "n_points": "", "n_converged": "", "a_mean": "", "angle_in_plane_min": "rad", "frame": "",
    "angle_in_plane_max": "rad", "status_counts": "", "failures": "", "a_steady_file": "",
    "transient_method": "", "transient_t_end": "s", "transient_t_steady": "s",
    "transient_steady": "", "transient_max_difference": "", "transient_steps": "",
}

history_figure = figures.history_figure
"""Kept here for scripts that imported it from the scene (now in
:mod:`fenicsvoid.orientation.figures`)."""

_COMPONENTS = ("a11", "a12", "a13", "a22", "a23", "a33")

HISTORY_UNITS = {"t": "s", **dict.fromkeys(_COMPONENTS, ""), "residual_norm": "1/s"}
"""Units of the transient's ``history.csv``: time, a_ij(t), ``‖F(a(t))‖₂ = ‖da/dt‖₂``."""

POINT_UNITS = {
    "point": "", **dict.fromkeys(_COMPONENTS, ""), "lambda1": "", "lambda2": "", "lambda3": "",
    "angle_in_plane": "rad", "iterations": "", "residual_norm": "1/s", "status_code": "",
    "growth_rate": "1/s",
}
"""Units of ``points.csv``: point index, steady a_ij and eigenvalues, the in-plane angle,
Newton iterations, ``‖F(a)‖₂``, the index into :data:`fenicsvoid.orientation.newton.STATUSES`
and the largest real part of the Jacobian's eigenvalues."""


def principal_axes(a):
    """Eigenvalues (descending) and principal direction of tensors a (N, 3, 3).

    Returns:
        (eigenvalues (N, 3), p (N, 3)) with p the unit eigenvector of the largest eigenvalue,
        signed so that its largest component is positive.
    """
    lam, vec = np.linalg.eigh(a)
    return lam[..., ::-1], _signed(vec[..., :, -1])


def _signed(p):
    """Directions p (N, 3) with the sign that makes their largest component positive."""
    k = np.argmax(np.abs(p), axis=-1)
    return p * np.sign(np.take_along_axis(p, k[..., None], axis=-1))


def angle_in_plane(p):
    """In-plane angle (rad) of directions p (N, 3) (module docstring).

    Measured in the (X2, X3) plane from the flow axis X3 towards the gradient axis X2, folded
    into (−π/2, π/2].
    """
    ang = np.arctan2(p[..., 1], p[..., 2])
    ang = np.where(ang > math.pi / 2, ang - math.pi, ang)
    return np.where(ang <= -math.pi / 2, ang + math.pi, ang)


def _embed(a2):
    a = np.zeros((*a2.shape[:-2], 3, 3))
    a[..., 1:, 1:] = a2
    return a


def _gradients(case):
    """L per point (N, 3, 3) or shared (3, 3), made deviatoric, and the notes about it."""
    flow = case.flow
    notes = _flow_notes(flow)
    if flow.type == "file":
        L = load_gradient_file(case)
        tr = np.abs(np.trace(L, axis1=1, axis2=2))
        scale = np.maximum(np.abs(L).max(axis=(1, 2)), 1e-300)
        rel = float((tr / scale).max())
        if rel > TRACE_TOLERANCE:
            notes.append(f"L_file gradients are not trace-free (largest |tr L|/max|L_ij| = "
                         f"{rel:.3g}): their deviatoric part is used (spec 06 §9 A2)")
        return kinematics.deviatoric(kinematics.from_frame(L, flow.frame)), notes
    if flow.type == "custom":  # rotated from [flow] frame by the table
        return kinematics.deviatoric(flow.velocity_gradient), notes
    # exact for the named types: TA is 0 (deviatoric(L) leaves ~ε̇·1e-17 for some γ̇/ε̇)
    return kinematics.velocity_gradient(flow.type, flow.shear_rate, flow.shear_to_extension,
                                        deviatoric=True), notes


def _flow_notes(flow):
    """The summary's remarks on the flow; TA/STA in this scene's terms (module docstring)."""
    if flow.type in ("TA", "STA"):
        same = "L = 0: every tensor is steady" if flow.type == "TA" else "it is SS"
        return [f"flow type {flow.type} is not trace-free: its deviatoric part is used ({same}; "
                "spec 06 §9 A2), also for shear_rate_c and the model's rate"]
    return list(flow.notes)


def _compute(case):
    """All results of the scene (rank 0)."""
    opts, tm = case.orientation, case.time
    model = opts.build_model()
    L3, notes = _gradients(case)
    field = L3.ndim == 3
    dim = opts.dimension
    L = kinematics.in_plane_gradient(L3) if dim == 2 else L3
    frame = case.flow.frame
    if isinstance(opts.initial, str):
        a0 = np.eye(dim) / dim
    else:
        a0 = kinematics.from_frame(np.array(opts.initial), frame)
        a0 = a0[1:, 1:] if dim == 2 else a0
    n = L.shape[0] if field else 1
    a0n = np.broadcast_to(a0, (n, dim, dim)).copy()
    res = newton.steady_state(model, L, a0n, tol=opts.tolerance, max_iter=opts.max_iterations)
    a3 = _embed(res.a) if dim == 2 else res.a
    lam, p = principal_axes(a3)
    ang = angle_in_plane(p)  # frame-free: from the flow axis towards the gradient axis
    # what the run reports is in the case's frame (exact: entries permuted and signed; p is
    # rotated and signed again rather than solved for once more)
    a3 = kinematics.to_frame(a3, frame)
    p = _signed(kinematics.to_frame(p, frame, order=1))
    rate = kinematics.scalar_rate(L3 if not field else L3[0])
    out = {
        "a_steady": a3[0], "eigenvalues": lam[0], "principal_direction": p[0],
        "angle_in_plane": float(ang[0]), "model": model.name,
        "closure": getattr(model.closure, "name", opts.closure), "shape_factor": model.kappa,
        "dimension": dim, "shear_rate_c": float(rate), "frame": frame,
    }
    if not field:
        if not res.converged[0]:
            raise RuntimeError(f"Newton steady state did not converge: {res.status[0]}: "
                               f"{res.reason[0]}")
        out.update({"newton_iterations": int(res.iterations[0]),
                    "residual_norm": float(res.residual_norm[0]), "converged": True,
                    "status": res.status[0], "initial_guess_used": res.guess[0],
                    "growth_rate": float(res.growth_rate[0]),
                    "fd_fallback": bool(res.fallback[0])})
        if res.reason[0]:
            out["reason"] = res.reason[0]
    else:
        statuses, counts = np.unique(res.status, return_counts=True)
        bad = np.flatnonzero(~res.converged)
        out.update({
            "newton_iterations": int(res.iterations.max()),
            "residual_norm": float(res.residual_norm.max()),
            "converged": bool(res.all_converged), "n_points": int(n),
            "n_converged": int(res.converged.sum()), "a_mean": a3.mean(axis=0),
            "angle_in_plane_min": float(ang.min()), "angle_in_plane_max": float(ang.max()),
            "status_counts": {str(s): int(c) for s, c in zip(statuses, counts, strict=True)},
            "failures": [{"point": int(i), "status": res.status[i], "reason": res.reason[i]}
                         for i in bad[:20]],
            "fd_fallback": int(res.fallback.sum()), "a_steady_file": "a_steady.npy",
        })
        if bad.size:
            notes.append(f"{bad.size} of {n} points did not converge; see failures and "
                         "points.csv")
    if res.fallback.any():
        notes.append("a closure or model used its finite-difference fallback (repeated "
                      "eigenvalues) at some points (spec 06 §4)")
    points = None
    if field:
        code = np.array([newton.STATUSES.index(s) for s in res.status], dtype=float)
        points = {"point": np.arange(n)}
        for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
            points[f"a{i + 1}{j + 1}"] = a3[:, i, j]
        points.update({"lambda1": lam[:, 0], "lambda2": lam[:, 1], "lambda3": lam[:, 2],
                       "angle_in_plane": ang, "iterations": res.iterations,
                       "residual_norm": res.residual_norm, "status_code": code,
                       "growth_rate": res.growth_rate})
    history = None
    if opts.transient:
        history, info = _transient(model, L if not field else L[0], a0, res.a[0], tm, dim,
                                   frame)
        out.update(info)
    return out, notes, history, (a3 if field else None), points


def _transient(model, L, a0, a_newton, tm, dim, frame):
    """History columns and summary entries of the transient, tensors in the case's ``frame``."""
    g = max(float(np.max(newton._flow_scale(L))), 1e-300)
    if tm.dt > 0:
        tr = transient.rk4(model, L, a0, tm.t_end, dt=tm.dt, steady_tol=None)
    else:
        t_end = tm.t_end if tm.t_end > 0 else 1e4 / g
        tr = transient.integrate(model, L, a0, t_end,
                                 steady_tol=None if tm.t_end > 0 else tm.steady_tolerance)
    a = tr.a[:, 0]
    a3 = kinematics.to_frame(_embed(a) if dim == 2 else a, frame)
    an3 = kinematics.to_frame(_embed(a_newton) if dim == 2 else a_newton, frame)
    hist = {"t": tr.t}
    for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        hist[f"a{i + 1}{j + 1}"] = a3[:, i, j]
    hist["residual_norm"] = tr.residual_norm[:, 0]
    info = {"transient_method": tr.method, "transient_t_end": float(tr.t[-1]),
            "transient_t_steady": tr.t_steady, "transient_steady": bool(tr.steady),
            "transient_max_difference": float(np.abs(a3[-1] - an3).max()),
            "transient_steps": int(len(tr.t) - 1)}
    hist["_newton"] = an3
    return hist, info


def _write(folder, result):
    """Write the history CSV and figure, and for a field a_steady.npy and points.csv (rank 0).

    Column units: :data:`HISTORY_UNITS` and :data:`POINT_UNITS`.
    """
    data = result.data
    if data["field"] is not None:
        np.save(folder.file("a_steady.npy"), data["field"])
        folder.write_csv("points.csv", data["points"], POINT_UNITS)
        if data["figures"]:
            figures.points_figure(data["points"], folder.file("points.png"))
    if data["history"] is not None:
        cols = {k: v for k, v in data["history"].items() if not k.startswith("_")}
        folder.write_csv("history.csv", cols, HISTORY_UNITS)
        if data["figures"]:
            figures.history_figure(data["history"], folder.file("history.png"))


def run(case, comm):
    """Run an orientation case (numpy on rank 0, broadcast to all ranks).

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "orientation"``.
        comm: MPI communicator.

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: on every rank if the computation fails on rank 0 (with its reason).
    """
    with progress.stage("orientation"):
        _, (res, notes, history, field, points) = output.compute_on_root(
            comm, lambda: _compute(case))
    units = {k: UNITS[k] for k in res}
    return output.Result(output._plain(res), units, notes,
                         {"history": history, "field": field, "points": points,
                          "figures": case.output.figures}, _write)
