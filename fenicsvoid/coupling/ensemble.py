# SPDX-License-Identifier: MIT
"""Streamlines × initial angles over MPI sub-communicators (DESIGN "MPI", spec 07 §2.5).

The streamlines are computed first, collectively on the macro flow's communicator (every rank
holds all of them). The fibre ensemble then splits the communicator with ``comm.Split`` into
``n_groups`` contiguous groups (default: one per rank); each group builds its own fibre
problem (FEA: one mesh and one Newtonian factorisation per group, used for all its
streamlines), takes the streamlines ``i ≡ group (mod n_groups)`` (round robin; all initial
angles of a streamline stay in one group, vectorised), and the results of each group's rank 0
are all-gathered and put back in streamline order. Every rank returns the same list, and the
numbers do not depend on the number of groups: serial equals 2 ranks (the FEA of a group of one
rank is the serial FEA; a group of several ranks distributes its mesh, which changes the
results only at solver tolerance).

Sub-communicators are not freed: dolfinx and PETSc objects built on them may outlive the call.
"""

import time

from mpi4py import MPI

import numpy as np

from fenicsvoid.coupling import fibre_fem, gnf_response, jeffery2d

__all__ = ["FIDELITIES", "fibre_ensemble", "map_streamlines", "response_table", "split",
           "tip_error"]

FIDELITIES = ("jeffery", "fea", "fea_gnf", "fea_gnf_table")
"""Fibre models: the 2D Jeffery fast path, Newtonian FEA by superposition, shear-thinning FEA
(outer Newton at every RK4 stage), shear-thinning FEA from a response table
(:mod:`fenicsvoid.coupling.gnf_response`, built by :func:`response_table`)."""


def split(comm, n_groups=None):
    """Split ``comm`` into ``n_groups`` contiguous groups (default one per rank).

    Returns:
        ``(sub, color, n_groups)``.
    """
    n = comm.size if n_groups is None else int(n_groups)
    if not 1 <= n <= comm.size:
        raise ValueError(f"n_groups: expected 1 … {comm.size}, found {n_groups!r}")
    color = comm.rank * n // comm.size
    return comm.Split(color, comm.rank), color, n


def map_streamlines(task, lines, comm, *, n_groups=None, setup=None):
    """Run ``task(line, state, sub)`` for every streamline over sub-communicators (collective).

    Args:
        task: function of (streamline, per-group state, sub-communicator) → picklable result.
        lines: list of streamlines (identical on every rank).
        comm: the communicator to split.
        n_groups: number of groups.
        setup: ``setup(sub) -> state`` run once per group (e.g. the fibre FEA).

    Returns:
        list of results in streamline order, identical on every rank.
    """
    sub, color, n = split(comm, n_groups)
    error = None
    mine = {}
    try:
        state = setup(sub) if setup is not None else None
        for i in range(color, len(lines), n):
            mine[i] = task(lines[i], state, sub)
    except Exception as exc:  # re-raised on every rank below
        error = f"{type(exc).__name__}: {exc}"
    errors = [e for e in comm.allgather(error) if e is not None]
    if errors:
        raise RuntimeError(f"fibre ensemble failed: {errors[0]}")
    merged = {}
    for part in comm.allgather(mine if sub.rank == 0 else {}):
        merged.update(part)
    return [merged[i] for i in range(len(lines))]


def fibre_ensemble(lines, comm, *, fidelity="jeffery", theta0=None, viscosity=None, law=None,
                   n_groups=None, stride=1, aspect_ratio=6.0, semi_major=42e-6,
                   radius_factor=2.0, sizes=fibre_fem.DEFAULT_SIZES, options=None,
                   labels=None, table=None):
    """Fibre histories for streamlines × initial angles (collective over ``comm``).

    Args:
        lines: streamlines (:func:`fenicsvoid.coupling.streamlines.streamlines`).
        comm: communicator to split.
        fidelity: one of :data:`FIDELITIES`.
        theta0: initial angles (rad), default the 13 of spec 07 §2.5.
        viscosity: μ (Pa·s) for ``"jeffery"`` / ``"fea"`` (a law for Jeffery's local μ).
        law: viscosity law for ``"fea_gnf"``.
        n_groups: sub-communicators (default one per rank).
        stride: RK4 step in sampling intervals.
        aspect_ratio: fibre r_e.
        semi_major: fibre half-length a (m).
        radius_factor: FEA domain radius R/a (m = 4 ↔ R = 2a).
        sizes: FEA mesh sizes (units of b).
        options: PETSc options (FEA).
        labels: only these streamline labels (e.g. the feature streamlines); default all.
        table: :class:`fenicsvoid.coupling.gnf_response.ResponseTable` of ``"fea_gnf_table"``.

    Returns:
        ``(histories, wall_time)``: list of :class:`fenicsvoid.coupling.frames.FibreHistory`
        in the order of ``lines`` (filtered by ``labels``), and the wall time (s, max over ranks).
    """
    if fidelity not in FIDELITIES:
        raise ValueError(f"fidelity: expected one of {FIDELITIES}, found {fidelity!r}")
    if fidelity == "fea_gnf" and law is None:
        raise ValueError("law: the shear-thinning FEA path needs a viscosity law")
    if fidelity == "fea_gnf_table" and table is None:
        raise ValueError("table: the tabulated shear-thinning FEA path needs a response table")
    if fidelity in ("jeffery", "fea") and viscosity is None:
        raise ValueError(f"viscosity: the {fidelity} path needs a viscosity")
    chosen = [ln for ln in lines if labels is None or ln.label in labels]
    start = time.perf_counter()

    def setup(sub):
        if fidelity in ("jeffery", "fea_gnf_table"):
            return None
        return fibre_fem.FibreFEA(sub, aspect_ratio=aspect_ratio, semi_major=semi_major,
                                  radius_factor=radius_factor, sizes=sizes, options=options)

    def task(line, fea, sub):
        if fidelity == "jeffery":
            return jeffery2d.along_streamline(line, theta0=theta0, viscosity=viscosity,
                                              aspect_ratio=aspect_ratio, semi_major=semi_major,
                                              stride=stride)
        if fidelity == "fea":
            return fea.along_streamline(line, theta0=theta0, viscosity=viscosity, stride=stride)
        if fidelity == "fea_gnf_table":
            return fibre_fem.along_streamline_table(
                line, table, theta0=theta0, stride=stride,
                semi_axes=(semi_major, semi_major / aspect_ratio),
                info={"radius_factor": radius_factor})
        return fea.along_streamline_gnf(line, law, theta0=theta0, stride=stride)

    out = map_streamlines(task, chosen, comm, n_groups=n_groups, setup=setup)
    return out, comm.allreduce(time.perf_counter() - start, op=MPI.MAX)


def response_table(lines, comm, law, *, n_groups=None, angles=33, aspect_ratio=6.0,
                   semi_major=42e-6, radius_factor=2.0, sizes=fibre_fem.DEFAULT_SIZES,
                   options=None, rates=None):
    """The shear-thinning fibre's response table for these streamlines (collective).

    The rate rows (:meth:`gnf_response.ResponseTable.rate_nodes` of the law over the γ̇ sampled
    on all ``lines``, or the given ``rates``), each cut into one contiguous block of χ nodes per
    group, are dealt round robin to the sub-communicators, each with its own fibre mesh and
    Newtonian factorisation (the outer Newton's tangent), and all-gathered.

    Returns:
        ``(table, wall_time)``; the table is identical on every rank.
    """
    start = time.perf_counter()
    if rates is None:
        gd = np.concatenate([np.asarray(ln.gamma_dot, float) for ln in lines])
        rates = gnf_response.ResponseTable.rate_nodes(gd, law)
    rates = [float(r) for r in rates]
    chi = np.linspace(0.0, 0.5 * np.pi, int(angles))

    def setup(sub):
        return fibre_fem.FibreFEA(sub, aspect_ratio=aspect_ratio, semi_major=semi_major,
                                  radius_factor=radius_factor, sizes=sizes)

    def task(item, fea, sub):
        rate, part = item
        return gnf_response.ResponseTable.solve_row(fea, law, rate, chi[part], options=options)

    # (rate, contiguous χ block) tasks: every group works even with one rate node; each block
    # warm-starts along its own χ
    groups = comm.size if n_groups is None else int(n_groups)
    blocks = [b for b in np.array_split(np.arange(len(chi)), min(groups, len(chi))) if b.size]
    items = [(r, b) for r in rates for b in blocks]
    parts = map_streamlines(task, items, comm, n_groups=n_groups, setup=setup)
    rows = [gnf_response.ResponseTable.join(parts[i * len(blocks):(i + 1) * len(blocks)])
            for i in range(len(rates))]
    table = gnf_response.ResponseTable.from_rows(law, chi, rates, rows)
    return table, comm.allreduce(time.perf_counter() - start, op=MPI.MAX)


def tip_error(comm, law=None, *, table=None, aspect_ratio=6.0, semi_major=42e-6,
              radius_factor=2.0, sizes=fibre_fem.DEFAULT_SIZES, angles=33):
    """The FEA path's tip-pressure discretisation error at its strongest suction (collective).

    The state: the strain angle χ* (and, with a response table, its rate node) of the most
    negative surface pressure per μ(γ̇)γ̇ over χ ∈ [0, π/2] (the table's nodes, or ``angles``
    nodes of the Newtonian superposition). At χ* the estimate of
    :func:`fenicsvoid.fibre.convergence.estimate` (the tip zone refined 2× and 4×, Richardson
    with the observed order) runs on the first sub-communicator.

    Returns:
        dict: ``chi`` (rad), ``rate`` (1/s, None when Newtonian), ``p_min`` (the three rung
        values per μ(γ̇)γ̇), ``order`` (None when not asymptotic), ``relative_error`` (estimated
        ``|p_min − p∞|/|p∞|`` of the given mesh), ``extrapolated_relative_error``, ``dofs``,
        ``asymptotic``, ``table_p_min`` (the table's node value the first rung repeats; None
        without a table), ``time`` (s).
    """
    from fenicsvoid.fibre import convergence, stokes

    start = time.perf_counter()
    if table is not None:
        hat = table.surface.min(axis=2)                       # (J, K)
        j, k = np.unravel_index(int(np.argmin(hat)), hat.shape)
        chi, rate, node = float(table.chi[k]), float(table.rates[j]), float(hat[j, k])
    else:
        chi, rate, node = None, None, None

    def setup(sub):
        return fibre_fem.FibreFEA(sub, aspect_ratio=aspect_ratio, semi_major=semi_major,
                                  radius_factor=radius_factor, sizes=sizes)

    def task(_, fea, sub):
        c = chi
        if c is None:
            grid = np.linspace(0.0, 0.5 * np.pi, int(angles))
            ext = fea.surface_extremes(gnf_response.strain(grid, 0.5))
            c = float(grid[int(np.argmin(ext["min"]))])
        L_nd = gnf_response.strain(c, 0.5)
        nonlinear = None
        if law is not None and not law.newtonian:
            nonlinear = stokes.NonlinearStokes(fea.problem, fea.sup,
                                               stokes.ScaledLaw(law, rate),
                                               torque_tolerance=1e-8 * fea.r_e ** 2)
        est = convergence.estimate(fea.problem, L_nd, nonlinear=nonlinear,
                                   superposition=fea.sup, sizes=sizes)
        r = est.p_min
        scale = 1.0
        if nonlinear is not None:
            scale = nonlinear.law.reference / float(law.viscosity(rate))
        ref = abs(r.extrapolated)
        return {"chi": c, "rate": rate, "p_min": [v * scale for v in r.values],
                "order": r.order, "asymptotic": r.asymptotic,
                "relative_error": r.error / ref, "extrapolated_relative_error":
                r.extrapolated_error / ref, "dofs": list(est.dofs), "table_p_min": node}

    out = map_streamlines(task, [None], comm, setup=setup)[0]
    out["time"] = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
    return out
