# SPDX-License-Identifier: MIT
"""Benchmark of the single-fibre FEA: speed against error on a refinement ladder (spec 05 §8, §10).

For each rung of a 2D ladder (ellipse r_e = 6 in a disk, simple shear, P2/P1 on curved P2
geometry) the benchmark measures

* DOFs, assembly + LU factorisation time and the mean back-substitution time of the unit
  solutions (:class:`fenicsvoid.fibre.stokes.Superposition`, one factorisation per mesh);
* the wall time of one whole Newtonian orbit by superposition (RK4, Δt = 0.1/γ̇, the scene's
  integrator :func:`fenicsvoid.fibre.motion.integrate`, surface-pressure extremes at every step),
  and of the whole run (mesh + factorisation + orbit);
* the time of one shear-thinning RK4 step (power law n = 0.5, γ̇_ε = 1e-3: the three new stages
  and the next step's first stage, each a torque-free nonlinear solve, i.e. an outer Newton on φ̇
  around SNES, warm-started from the previous stage), on rungs up to ``--gnf-max-dofs``;
* the errors against Jeffery (:mod:`fenicsvoid.jeffery`): period (relative), angular velocity
  (largest |φ̇ − φ̇_J| over the orbit over max |φ̇_J|, and relative at φ = 0 and π/2) and tip
  pressure (relative at φ = π/4, exact −(1 + r_e)μγ̇ (spec 05 §3.6), and the largest difference
  over the orbit over max |p_tip,J|, as the scene reports it).

Optionally (``--3d``) coarse 3D rungs: a prolate spheroid r_e = 6 in a ball R = 10a, one set of
unit solutions, the rate error at φ = 0 and π/2 and the tip-pressure error at φ = π/4 against
Jeffery (spec 05 §10 table), both for the P1 vertex value (``tip_error_p1``) and the recovered
surface pressure (``tip_error``, :class:`fenicsvoid.fibre.stokes.SurfaceTraction`). Rungs 3d-c
and 3d-d refine only the tips, for the tip-pressure convergence curve; 3d-e refines the rest of
the surface at 3d-c's tip size, 3d-f surface and growth together (for the iterative solver:
MUMPS needs > 7 GB beyond ~150k DOFs). Each 3D rung also reports the in-plane orbit errors by
superposition (:func:`_orbit_3d`): ``rate_error_max`` (max |φ̇ − φ̇_J| / max |φ̇_J|, as in 2D),
``period_error`` (quadrature of dφ/φ̇ over 2π) and ``tip_error_max(_p1)`` over the orbit.

Measured (serial, OPENBLAS_NUM_THREADS=1, LU, machine shared with other jobs: load 3–8 on
2 cores, so wall ≈ 2–4× CPU; CPU s of mesh + factorisation + 14 solves):

======  ======  =====  ===  =====  ========  ================  ================
rung    h_tip   DOFs   sol  CPU s  rate π/2  p_tip P1 (tips)   recovered (tips)
======  ======  =====  ===  =====  ========  ================  ================
3d-a    0.25    99k    LU   116    1.65 %    −51 %             −94 %
3d-b    0.125   129k   LU   155    1.64 %    −7.1 %            −72 %
3d-c    0.0625  140k   LU   193    1.25 %    +10.3 %           −6.3 %
3d-d    0.031   151k   LU   215    1.02 %    +12.1 %           +2.5 %
3d-e    0.0625  166k   it   258    1.00 %    +28 % / +0.9 %    +16 % / −49 %
3d-h    0.0156  164k   it   273    0.99 %    −6.0 % / −3.6 %   −6.8 % / −10.8 %
======  ======  =====  ===  =====  ========  ================  ================

(rate π/2 = relative error of Ψ̇ with the fibre along the flow, the slowest orientation;
rate errors at φ = 0 and π/4 are 3e-4 and < 1e-3; over the orbit ``rate_error_max`` is 2.8e-4
and the period error +0.49 % at 3d-e; p_tip at φ = π/4, mean of both tips unless two values are
given; "it" = MINRES, 57–59 iterations per unit solve.) Peak RSS 13.4 GB at 3d-d (MUMPS with
ICNTL(14) = 80) against 1.3 GB for MINRES at 3d-e. The mean tip value seemed to level off near
+12 %, but 3d-e shows the two tips of one mesh at −19.8 and −15.7 (P1): the pole value depends
on the irregular fan of cells at each pole. The exact surface pressure is quadratic in the
normal (spec 05 §3.3) and falls by ~25 % of the tip value within 0.1b of the axis
(|n_⊥| = 0.5), so h_tip = b/16 puts one or two cells on the cap. At h_tip = b/64 (3d-h, no
more DOFs than 3d-e) the two poles agree within 2.5 % and the P1 mean is −4.8 % (recovered
−8.8 %): the pole noise is gone and the error now comes from below, set by the cap beyond the
pole (growth 0.3, surface 0.333b), which 3d-g (tip growth 0.2) and 3d-i (b/128) are meant to
separate (not yet measured).

The cap fit of the tip pressure (``tip_error_fit``, :mod:`fenicsvoid.fibre.tip`) removes the
pole noise. Measured on 2 ranks, MINRES (11 unit solves, 55–100 iterations each), quiet
machine (wall ≈ CPU per rank); run = mesh + unit solves + the orbit quadratures:

======  ======  =====  =====  ========  ======  ================  ================  ========
rung    h_tip   DOFs   run s  rate max  period  p_tip P1 (tips)   fit (tips)        fit max
======  ======  =====  =====  ========  ======  ================  ================  ========
3d-d    b/32    151k   85     2.8e-4    +0.50%  +1.0 / +23.3 %    −0.8 / +1.0 %     0.94 %
3d-h    b/64    164k   106    2.7e-4    +0.48%  −6.0 / −3.6 %     +1.3 / +0.3 %     0.81 %
3d-i    b/128   174k   129    2.5e-4    +0.44%  +1.7 / −0.4 %     −0.06 / −0.21 %   0.15 %
======  ======  =====  =====  ========  ======  ================  ================  ========

(rate max = max |φ̇ − φ̇_J| / max |φ̇_J| over the orbit, the relative error at φ = π/2 being
1.0 / 0.99 / 0.90 %; tips at φ = π/4; fit max = the largest difference over the orbit of the
mean fitted tip over max |p_tip,J|.) The issue's 3D target (rate < 0.5 %, tip < 2 %, < 3 min)
holds from 3d-d on.

``--linear iterative`` (or ``iterative-gamg``) solves the 3D unit problems by MINRES with the
block preconditioner of :func:`fenicsvoid.fibre.stokes.block_solver` (AMG on the velocity, the
pressure mass matrix on the Schur block; one set-up for the 14 right-hand sides) instead of LU;
the rows then carry the Krylov iterations of each unit solve, ``factor_time`` is the assembly +
AMG set-up, and ``setup_cpu`` the CPU seconds of mesh + set-up + unit solves (max over ranks).

Solver options (``--petsc KEY=VALUE ...``) go to the unit-solution solver of every rung, e.g.
``mat_mumps_icntl_7=5`` (METIS ordering; 0 AMD, 3 SCOTCH, 4 PORD, 7 automatic),
``mat_mumps_icntl_28=2 mat_mumps_icntl_29=1`` (parallel PT-SCOTCH analysis),
``mat_mumps_icntl_35=1 mat_mumps_cntl_7=1e-10`` (block low-rank factors), or an iterative
solver. Set ``OPENBLAS_NUM_THREADS=1`` when the ranks fill the cores (OpenBLAS-pthread
otherwise oversubscribes them inside MUMPS).

The ladder varies the tip and surface sizes (units of b), the near-field cap and growth, and the
domain factor m = R/a (2D confinement decays only as (a/R)², so the period needs m ≳ 40).

Figures: the Pareto plot (each error against the wall time of a whole orbit run) and the
tip-pressure convergence curve (error against the tip size h_tip/b, with the slope of the rate
error for comparison).

``--tip-ladder``: the tip-pressure error estimate (:mod:`fenicsvoid.fibre.convergence`) at the
Table 5.2 state (2D, SS, R = 10a, φ = 0.7762 rad, power law n = 1, 0.5, 0.2, γ̇_ε = 1e-3, the
2D default sizes as base): per rung the P1 surface minimum, its distance from the tip, DOFs and
CPU seconds (mesh + unit solutions + torque-free solve, max over ranks; the base rung cold, the
refined ones warm-started), then the observed order, the extrapolated value and the estimated
errors (:func:`tip_ladder`). Measured (serial, load 3–5 on 2 cores, wall s):

=====  ==============================  =====  ========  ===========  ==============
n      P_min on the rungs f = 1, 2, 4  order  P_min∞    err(f = 1)   err(P_min∞)
=====  ==============================  =====  ========  ===========  ==============
1.0    −7.0945, −7.0947, −7.0945       –      −7.0945   < 1e-4       2e-4 (noise)
0.5    −4.2203, −4.3315, −4.3813       1.16   −4.422    0.20 (4.6 %) 0.04
0.2    −2.6422, −2.7515, −2.8286       0.50   −3.014    0.37 (12 %)  0.19
=====  ==============================  =====  ========  ===========  ==============

(25k, 38k, 106k DOFs; n = 0.2: base cold solve 11–27 s, rungs 24 s and 83 s.)

Run from the tree root (2 ranks): ``mpirun -n 2 .venv/bin/python scripts/bench_fibre.py
[--out DIR] [--quick] [--3d] [--rungs NAME ...] [--gnf-max-dofs N] [--tip-ladder]
[--orbits RUNG ...]``. ``--orbits`` runs whole planar orbits (simple shear, n = 1, 0.5, 0.2) on
the named rungs and writes ``DIR/bench_fibre_orbits.json``: half period and pressure minima
against the finest rung given, against the CPU seconds of each orbit. Writes
``DIR/bench_fibre.json``, ``DIR/bench_fibre_pareto.png`` and ``DIR/bench_fibre_tip.png`` (rank 0)
and prints a table. ``--quick``: two 2D rungs (< 2 min).
"""

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fenicsvoid import compat, kinematics, rheology  # noqa: E402
from fenicsvoid.fibre import convergence, geometry, motion, stokes  # noqa: E402
from fenicsvoid.jeffery import orbits, pressure  # noqa: E402

R_E = 6.0
SHEAR2 = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))  # γ̇ = 1
SHEAR3 = kinematics.deviatoric(kinematics.velocity_gradient("SS"))
DT = 0.1

# (name, m = R/a, tip, surface, far, growth): sizes in units of b
LADDER_2D = [
    ("2d-a", 10.0, 0.1, 0.25, 3.0, 0.3),
    ("2d-b", 20.0, 0.05, 0.2, 3.0, 0.25),
    ("2d-c", 40.0, 0.05, 0.1, 3.0, 0.2),
    ("2d-d", 40.0, 0.025, 0.1, 3.0, 0.2),
    ("2d-e", 40.0, 0.0125, 0.05, 2.0, 0.2),
    ("2d-f", 80.0, 0.00625, 0.05, 2.0, 0.15),
    ("2d-g", 80.0, 0.05, 0.1, 3.0, 0.2),
    ("2d-h", 80.0, 0.0125, 0.05, 2.0, 0.2),
]
QUICK_2D = ["2d-a", "2d-d"]
LADDER_3D = [
    ("3d-a", 10.0, 0.25, 0.5, 6.0, 0.3),
    ("3d-b", 10.0, 0.125, 0.333, 6.0, 0.3),
    ("3d-c", 10.0, 0.0625, 0.333, 6.0, 0.3),   # tip refinement only (tip-pressure curve)
    ("3d-d", 10.0, 0.03125, 0.333, 6.0, 0.3),
    ("3d-e", 10.0, 0.0625, 0.25, 6.0, 0.3),    # finer surface at 3d-c's tip: what sets p_tip
    ("3d-f", 10.0, 0.03125, 0.2, 6.0, 0.2),    # surface and growth together (iterative only)
    ("3d-g", 10.0, 0.0625, 0.333, 6.0, 0.3, 0.2),  # tip ramp growth 0.2: dofs on the tip caps
    # the tip cap: p falls by ~25 % within 0.1b of the axis (|n_⊥| = 0.5), so h_tip ≪ 0.1b; a
    # halving of h_tip adds only ~(4π/g³) ln 2 cells per tip (≈ +11k DOFs)
    ("3d-h", 10.0, 0.015625, 0.333, 6.0, 0.3),
    ("3d-i", 10.0, 0.0078125, 0.333, 6.0, 0.3),
    # coarse, for the shear-thinning step against one factorisation (LU, ≤ --gnf-max-dofs)
    ("3d-z", 10.0, 0.25, 0.5, 6.0, 0.8),
]


def _wall(comm, start):
    return comm.allreduce(time.perf_counter() - start, op=MPI.MAX)


PETSC_OPTIONS = {}
"""Linear-solver options of every rung (``--petsc KEY=VALUE``), e.g. MUMPS orderings."""

LINEAR = {2: "lu", 3: "lu"}
"""Unit-solution solver per dimension (``--linear``: lu, iterative, iterative-gamg)."""


def _build(comm, dim, m, sizes):
    """Mesh, problem and superposition; returns them with the mesh and setup wall times."""
    start = time.perf_counter()
    axes = (R_E, 1.0) if dim == 2 else (R_E, 1.0, 1.0)
    pm = geometry.particle_mesh(comm, axes, m * R_E, sizes)
    mesh_time = _wall(comm, start)
    problem = stokes.StokesProblem(pm)
    sup = stokes.Superposition(problem, options=PETSC_OPTIONS or None, linear=LINEAR[dim])
    return problem, sup, mesh_time, _wall(comm, start)


def _local2(phi):
    return kinematics.local_gradient(SHEAR2, orbits.planar_rotation(phi))


def _orbit_2d(problem, sup):
    """One Newtonian orbit by superposition as the scene runs it; (orbit, wall time)."""
    comm = problem.comm

    def rate(phi):
        L_loc = _local2(phi)
        Y = sup.velocity(L_loc)
        return Y[2], lambda: problem.extremes(sup.surface_pressure(L_loc, Y))["tips"]

    period_j = orbits.tumbling_period(R_E)
    start = time.perf_counter()
    orb = motion.integrate(rate, 0.0, dt=DT, t_end=3 * period_j, stall_tolerance=1e-12,
                           stop_at_period=True)
    return orb, _wall(comm, start)


def _gnf_step_2d(problem, sup, n=0.5):
    """Wall time of one RK4 step (4 torque-free nonlinear solves) of a power law, n = ``n``."""
    comm = problem.comm
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, n, 1e-3), 1.0)
    gnf = stokes.NonlinearStokes(problem, sup, law)
    phi0 = 0.7762
    warm = {"omega": np.atleast_1d(sup.velocity(_local2(phi0))[2]), "w": None}

    def rate(phi):
        omega, w, _ = gnf.solve(_local2(phi), warm["omega"], warm["w"])
        warm["omega"], warm["w"] = omega, w
        return float(omega[0]), {}

    rate(phi0)  # the start (first stage of the first step) comes from the previous step
    snes0 = gnf.snes_iterations
    start = time.perf_counter()
    k1 = warm["omega"][0]
    k2, _ = rate(phi0 + 0.5 * DT * k1)
    k3, _ = rate(phi0 + 0.5 * DT * k2)
    k4, _ = rate(phi0 + DT * k3)
    rate(phi0 + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4))  # next step's first stage
    return _wall(comm, start), gnf.snes_iterations - snes0, gnf.continuations


def _gnf_step_3d(problem, sup, n=0.5, options=None):
    """One in-plane RK4 step of a power law (n = ``n``) in 3D; times against one factorisation.

    As :func:`_gnf_step_2d`: the orientation φ (θ = −π/2) advances by RK4 with φ̇ = (Z ω)·e1 of
    the torque-free ω of :class:`fenicsvoid.fibre.stokes.NonlinearStokes`, each stage warm-started
    by the previous one; the first solve (from the Newtonian superposition, continuation if
    needed) is timed separately. ``options`` go to the SNES (e.g. ``stokes.FROZEN_LU_OPTIONS``).

    Returns:
        dict: ``first_time``, ``step_time`` (wall s), ``step_cpu`` (CPU s, max over ranks),
        SNES iterations and refactorisations of the step.
    """
    comm = problem.comm
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, n, 1e-3), 1.0)
    gnf = stokes.NonlinearStokes(problem, sup, law, options=options)

    def local(phi):
        Z = kinematics.rotation_matrix(phi, -0.5 * math.pi, 0.0)
        return Z, kinematics.local_gradient(SHEAR3, Z)

    phi0 = 0.7762
    Z0, L0 = local(phi0)
    warm = {"omega": sup.velocity(L0)[3:], "w": None}

    def rate(phi):
        Z, L_loc = local(phi)
        omega, w, _ = gnf.solve(L_loc, warm["omega"], warm["w"])
        warm["omega"], warm["w"] = omega, w
        return float((Z @ omega)[0])

    start = time.perf_counter()
    k1 = rate(phi0)
    first = _wall(comm, start)
    snes0, refact0 = gnf.snes_iterations, gnf.refactorisations
    start, cpu = time.perf_counter(), time.process_time()
    k2 = rate(phi0 + 0.5 * DT * k1)
    k3 = rate(phi0 + 0.5 * DT * k2)
    k4 = rate(phi0 + DT * k3)
    rate(phi0 + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4))  # next step's first stage
    return {"first_time": first, "step_time": _wall(comm, start),
            "step_cpu": comm.allreduce(time.process_time() - cpu, op=MPI.MAX),
            "snes_iterations": gnf.snes_iterations - snes0,
            "refactorisations": gnf.refactorisations - refact0,
            "continuations": gnf.continuations}


def rung_2d(comm, name, m, tip, surface, far, growth, *, gnf_max_dofs=math.inf):
    """Measure one 2D rung; returns a dict of sizes, times and errors.

    The shear-thinning step is measured only if the rung has at most ``gnf_max_dofs`` DOFs.
    """
    sizes = geometry.MeshSizes(tip=tip, surface=surface, far=far, growth=growth)
    start = time.perf_counter()
    problem, sup, mesh_time, setup_time = _build(comm, 2, m, sizes)
    orb, orbit_time = _orbit_2d(problem, sup)
    run_time = _wall(comm, start)
    if orb.period is None:
        raise RuntimeError(f"{name}: no full period within three Jeffery periods")
    period_j = orbits.tumbling_period(R_E)
    rate_j = orbits.planar_angular_velocity(SHEAR2, orb.phi, R_E)
    tips_fe = np.array([r for r in orb.records]).mean(axis=1)
    tip_j = pressure.ellipse_pressure_extrema(_local2(orb.phi), (R_E, 1.0)).p_tip
    point = {}
    for label, phi in (("0", 0.0), ("pi2", 0.5 * math.pi)):
        exact = orbits.planar_angular_velocity(SHEAR2, phi, R_E)
        point[label] = float(sup.velocity(_local2(phi))[2] / exact - 1.0)
    L4 = _local2(0.25 * math.pi)
    ext4 = problem.extremes(sup.surface_pressure(L4))
    tip_fe, tip_fit = ext4["tips"], ext4["tips_fit"]
    tip_exact = float(pressure.ellipse_pressure_extrema(L4, (R_E, 1.0)).p_tip)  # −(1 + r_e)
    out = {
        "name": name, "dim": 2, "domain_factor": m, "h_tip": tip, "h_surface": surface,
        "h_far": far, "growth": growth, "cells": problem.pmesh.n_cells, "dofs": problem.dofs,
        "mesh_time": mesh_time, "factor_time": sup.factor_time, "solve_time": sup.solve_time,
        "setup_time": setup_time, "orbit_time": orbit_time, "run_time": run_time,
        "steps": len(orb.t) - 1,
        "period": orb.period, "period_error": orb.period / period_j - 1.0,
        "rate_error_max": float(np.max(np.abs(orb.phi_rate - rate_j)) / np.max(np.abs(rate_j))),
        "rate_error_phi0": point["0"], "rate_error_phi_pi2": point["pi2"],
        "tip_pressure": float(tip_fe.mean()), "tip_pressure_exact": tip_exact,
        "tip_error": float(tip_fe.mean() / tip_exact - 1.0),
        "tip_error_max": float(np.max(np.abs(tips_fe - tip_j)) / np.max(np.abs(tip_j))),
        "tip_pressures_fit": [float(t) for t in tip_fit],
        "tip_error_fit": float(tip_fit.mean() / tip_exact - 1.0),
    }
    if problem.dofs <= gnf_max_dofs:
        step, its, cont = _gnf_step_2d(problem, sup)
        out.update({"gnf_step_time": step, "gnf_snes_iterations": its,
                    "gnf_continuations": cont,
                    "gnf_step_over_factor": step / max(sup.factor_time, 1e-300)})
    return out


def _orbit_3d(problem, sup, n_rate=4000, n_tip=360):
    """In-plane 3D orbit (θ = −π/2) by superposition: errors of φ̇, period and tip pressure.

    For an in-plane orbit φ̇ = ω·e1 (ω = Z Ψ̇) depends on φ only, so the period is the
    quadrature ``∫₀^{2π} dφ/φ̇`` (trapezoid rule on n_rate points: spectrally accurate for the
    periodic integrand; it gives the Jeffery period (5.68) to 1e-12 from the exact φ̇). The rate
    error is ``max |φ̇ − φ̇_J| / max |φ̇_J|`` as in 2D; the tip pressure (mean of both tips) is
    compared over n_tip orientations, ``max |p − p_J| / max |p_J|``, P1 and recovered.
    """
    axes = np.array([R_E, 1.0, 1.0])
    phis = np.linspace(0.0, 2 * math.pi, n_rate, endpoint=False)
    rate_fe, rate_j = np.empty(n_rate), np.empty(n_rate)
    for k, phi in enumerate(phis):
        Z = kinematics.rotation_matrix(phi, -0.5 * math.pi, 0.0)
        L_loc = kinematics.local_gradient(SHEAR3, Z)
        rate_fe[k] = (Z @ sup.velocity(L_loc)[3:])[0]
        rate_j[k] = (Z @ orbits.angular_velocity(SHEAR3, Z, axes))[0]
    period_fe = 2 * math.pi * np.mean(1.0 / np.abs(rate_fe))
    period_jq = 2 * math.pi * np.mean(1.0 / np.abs(rate_j))
    tips = {"p1": [], "fit": [], "rec": [], "exact": []}
    for phi in np.linspace(0.0, math.pi, n_tip, endpoint=False):
        Z = kinematics.rotation_matrix(phi, -0.5 * math.pi, 0.0)
        L_loc = kinematics.local_gradient(SHEAR3, Z)
        ext = problem.extremes(sup.surface_pressure(L_loc))
        tips["p1"].append(ext["tips"].mean())
        tips["fit"].append(ext["tips_fit"].mean())
        tips["rec"].append(sup.surface.extremes(sup.recovered_pressure(L_loc))["tips"].mean())
        tips["exact"].append(float(pressure.spheroid_tip_pressure(L_loc, axes)))
    exact = np.array(tips["exact"])
    scale = np.abs(exact).max()
    period_j = orbits.tumbling_period(R_E)
    return {"period": float(period_fe), "period_error": float(period_fe / period_j - 1.0),
            "period_quadrature_check": float(period_jq / period_j - 1.0),
            "rate_error_max": float(np.abs(rate_fe - rate_j).max() / np.abs(rate_j).max()),
            "tip_error_max_p1": float(np.abs(np.array(tips["p1"]) - exact).max() / scale),
            "tip_error_max_fit": float(np.abs(np.array(tips["fit"]) - exact).max() / scale),
            "tip_error_max": float(np.abs(np.array(tips["rec"]) - exact).max() / scale)}


def rung_3d(comm, name, m, tip, surface, far, growth, tip_growth=None, *,
            gnf_max_dofs=math.inf):
    """One 3D rung: one unit-solution set; rate errors at φ = 0, π/2, tip error at π/4, and
    the in-plane orbit errors of :func:`_orbit_3d` (``tip_growth``: growth of the tip ramp);
    with LU and at most ``gnf_max_dofs`` DOFs also one shear-thinning RK4 step
    (:func:`_gnf_step_3d`, plain Newton and the frozen LU), against one factorisation."""
    sizes = geometry.MeshSizes(tip=tip, surface=surface, far=far, growth=growth,
                               tip_growth=tip_growth)
    start, cpu = time.perf_counter(), time.process_time()
    problem, sup, mesh_time, setup_time = _build(comm, 3, m, sizes)
    cpu_setup = time.process_time() - cpu
    axes = np.array([R_E, 1.0, 1.0])
    out = {"name": name, "dim": 3, "domain_factor": m, "h_tip": tip, "h_surface": surface,
           "h_far": far, "growth": growth, "tip_growth": tip_growth,
           "cells": problem.pmesh.n_cells,
           "dofs": problem.dofs, "mesh_time": mesh_time, "factor_time": sup.factor_time,
           "solve_time": sup.solve_time, "setup_time": setup_time, "linear": sup.linear,
           "iterations": [int(n) for n in sup.iterations],
           # the orbit by superposition: the unit solves plus microseconds per RK4 stage
           "orbit_time": setup_time - mesh_time,
           "setup_cpu": comm.allreduce(cpu_setup, op=MPI.MAX),
           "setup_cpu_per_rank": comm.allgather(cpu_setup)}
    for label, phi in (("0", 0.0), ("_pi2", 0.5 * math.pi), ("_pi4", 0.25 * math.pi)):
        Z = kinematics.rotation_matrix(phi, -0.5 * math.pi, 0.0)
        L_loc = kinematics.local_gradient(SHEAR3, Z)
        Y = sup.velocity(L_loc)
        exact = orbits.angular_velocity(SHEAR3, Z, axes)
        # in-plane rate: the component of Ψ̇ (local) along the shear-plane normal
        err = np.linalg.norm(Y[3:] - exact) / np.linalg.norm(exact)
        out[f"rate_error_phi{label}"] = float(err)
        if label == "_pi4":
            ext = problem.extremes(sup.surface_pressure(L_loc))
            tip_fe, tip_fit = ext["tips"], ext["tips_fit"]
            tip_rec = sup.surface.extremes(sup.recovered_pressure(L_loc))["tips"]
            tip_exact = float(pressure.spheroid_tip_pressure(L_loc, axes))
            out["tip_pressure_p1"] = float(tip_fe.mean())
            out["tip_pressures_p1"] = [float(t) for t in tip_fe]
            out["tip_error_p1"] = float(tip_fe.mean() / tip_exact - 1.0)
            out["tip_pressures_fit"] = [float(t) for t in tip_fit]
            out["tip_error_fit"] = float(tip_fit.mean() / tip_exact - 1.0)
            out["tip_pressure"] = float(tip_rec.mean())  # recovered (SurfaceTraction)
            out["tip_pressures"] = [float(t) for t in tip_rec]
            out["tip_pressure_exact"] = tip_exact
            out["tip_error"] = float(tip_rec.mean() / tip_exact - 1.0)
    out.update(_orbit_3d(problem, sup))
    out["run_time"] = _wall(comm, start)
    if problem.dofs <= gnf_max_dofs and sup.linear == "lu":
        for label, opts in (("gnf", None), ("gnf_frozen", stokes.FROZEN_LU_OPTIONS)):
            step = _gnf_step_3d(problem, sup, options=opts)
            out.update({f"{label}_{k}": v for k, v in step.items()})
            out[f"{label}_step_over_factor"] = step["step_time"] / max(sup.factor_time, 1e-300)
    out["run_cpu"] = comm.allreduce(time.process_time() - cpu, op=MPI.MAX)
    return out


TIP_LADDER_N = (1.0, 0.5, 0.2)
"""Power indices of ``--tip-ladder``."""


def tip_ladder(comm, n, sizes=geometry.MeshSizes(tip=0.025, surface=0.1, far=3.0, growth=0.2),
               m=10.0):
    """The tip error estimate at the Table 5.2 state for power index n; a dict per rung.

    The base solve is cold (Newtonian superposition start, continuation if needed); CPU s are
    the max over ranks of mesh + unit solutions + solve of each rung.
    """
    L_loc = _local2(0.7762)
    cpu = time.process_time()
    pm = geometry.particle_mesh(comm, (R_E, 1.0), m * R_E, sizes)
    problem = stokes.StokesProblem(pm)
    sup = stokes.Superposition(problem)
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, n, 1e-3), 1.0)
    if n < 1.0:
        gnf = stokes.NonlinearStokes(problem, sup, law)
        omega, w, _ = gnf.solve(L_loc, [sup.velocity(L_loc)[2]])
    else:
        gnf, w, omega = None, sup.solution(L_loc), sup.velocity(L_loc)[2:]
    base_cpu = comm.allreduce(time.process_time() - cpu, op=MPI.MAX)
    cpu = time.process_time()
    est = convergence.estimate(problem, L_loc, law=law, nonlinear=gnf, superposition=sup,
                               solution=w, omega=omega)
    est_cpu = comm.allreduce(time.process_time() - cpu, op=MPI.MAX)
    r = est.p_min
    return {"n": n, "h_tip": list(est.h_tip), "dofs": list(est.dofs),
            "p_min": list(r.values), "d_min": list(est.d_min), "order": r.order,
            "extrapolated": r.extrapolated, "error": r.error,
            "extrapolated_error": r.extrapolated_error, "asymptotic": r.asymptotic,
            "p_tip": list(est.p_tip.values), "base_cpu": base_cpu, "estimate_cpu": est_cpu,
            "rung_wall": list(est.seconds), "snes_iterations": est.snes_iterations}


FILLETS = (0.2, 0.1, 0.05, 0.025, 0.0125)
"""r̄_κ = r_κ/diameter of the fillet study (the dissertation's range is 0.05–0.5)."""

CORNER_EXPONENT = 0.45552
"""1 − λ of the Stokes corner singularity at a 270° fluid corner (Dean & Montagnon 1949,
Moffatt 1964): the first root of sin(3πλ/2) = λ is λ = 0.54448, so the pressure near a sharp
90° edge grows like r^(λ−1) and a fillet of radius ρ caps it at O(ρ^(λ−1))."""


def fillet_rung(comm, fillet, *, r_c=6.0, m=20.0, cells_per_fillet=8, refine=1):
    """2D cylinder of r_c with corner radius ``fillet``·H1 (b = 1): surface minimum at φ = π/4.

    h_tip = r_κ/(``cells_per_fillet``·``refine``); the rest of the mesh is the scene's 2D
    default. Returns the minimum p̄, where it sits, the equivalent aspect ratio, DOFs and CPU s.
    """
    rho = 2.0 * fillet  # H1 = 2b
    cpu = time.process_time()
    sizes = geometry.MeshSizes(tip=rho / (cells_per_fillet * refine), surface=0.1, far=3.0,
                               growth=0.2)
    pm = geometry.cylinder_in_disk(comm, 2.0 * r_c, 2.0, rho, m * r_c, sizes)
    problem = stokes.StokesProblem(pm)
    sup = stokes.Superposition(problem)
    ext = problem.extremes(sup.surface_pressure(_local2(math.pi / 4)))
    w = [sup.velocity(_local2(phi))[2] for phi in (0.0, math.pi / 2)]
    return {"fillet": fillet, "refine": refine, "h_tip": sizes.tip, "dofs": problem.dofs,
            "pbar_min": float(ext["min"]), "x_min": [float(v) for v in ext["x_min"]],
            "pbar_tip": float(np.mean(ext["tips"])),
            "r_eq": float(math.sqrt(abs(w[0] / w[1]))),
            "cpu": comm.allreduce(time.process_time() - cpu, op=MPI.MAX)}


def fillet_study(comm):
    """The fillet → 0 limit (issue: how the minimum scales with the fillet radius).

    Each r̄_κ on two meshes (h_tip = r_κ/8 and r_κ/16) for the discretisation error; the
    observed exponent ``s`` of ``p̄_min = A + B ρ^(−s)`` from three successive halvings,
    ``s = log2((p_k+1 − p_k+2)/(p_k − p_k+1))`` (ρ halves from k to k + 1, so the singular
    part grows by 2^s), on each mesh family, against :data:`CORNER_EXPONENT`.
    """
    rows = [fillet_rung(comm, f, refine=k) for f in FILLETS for k in (1, 2)]
    exponents = {}
    for refine in (1, 2):
        p = [r["pbar_min"] for r in rows if r["refine"] == refine]
        exponents[f"h = r_k/{8 * refine}"] = [math.log2((p[k + 1] - p[k + 2]) / (p[k] - p[k + 1]))
                                              for k in range(len(p) - 2)]
    return {"rows": rows, "exponents": exponents, "corner_exponent": CORNER_EXPONENT}


def _fillet_table(study):
    head = (f"{'r_k/H1':>7} {'h_tip':>8} {'DOFs':>7} {'pbar_min':>9} {'x_min':>16} "
            f"{'pbar_tip':>9} {'r_eq':>7} {'CPU s':>6}")
    lines = [head, "-" * len(head)]
    for r in study["rows"]:
        x = ", ".join(f"{v:.3f}" for v in r["x_min"])
        lines.append(f"{r['fillet']:7.4f} {r['h_tip']:8.5f} {r['dofs']:7d} {r['pbar_min']:9.4f} "
                     f"{x:>16} {r['pbar_tip']:9.4f} {r['r_eq']:7.4f} {r['cpu']:6.1f}")
    for family, values in study["exponents"].items():
        lines.append(f"observed exponents s ({family}), r_k/H1 from {FILLETS[0]} down: "
                     + ", ".join(f"{e:.3f}" for e in values))
    lines.append(f"corner singularity 1 − λ = {study['corner_exponent']:.4f}")
    return "\n".join(lines)


def _tip_table(rows):
    head = (f"{'n':>4} {'rung':>4} {'h_tip':>8} {'DOFs':>7} {'P_min':>8} {'d_min':>7} "
            f"{'wall s':>7} | {'order':>5} {'P_min∞':>8} {'err(f=1)':>9} {'err(∞)':>8} "
            f"{'CPU base':>8} {'CPU est':>8}")
    lines = [head, "-" * len(head)]
    for r in rows:
        for k in range(3):
            tail = ""
            if k == 0:
                order = "-" if r["order"] is None else f"{r['order']:.2f}"
                tail = (f"{order:>5} {r['extrapolated']:8.4f} {r['error']:9.2e} "
                        f"{r['extrapolated_error']:8.2e} {r['base_cpu']:8.1f} "
                        f"{r['estimate_cpu']:8.1f}")
            lines.append(f"{r['n']:4.1f} {k:4d} {r['h_tip'][k]:8.5f} {r['dofs'][k]:7d} "
                         f"{r['p_min'][k]:8.4f} {r['d_min'][k]:7.4f} {r['rung_wall'][k]:7.1f} "
                         f"| {tail}")
    return "\n".join(lines)


def _table(rows):
    head = (f"{'rung':6} {'m':>4} {'h_tip':>7} {'DOFs':>8} {'fact s':>7} {'orbit s':>8} "
            f"{'run s':>7} {'GNF step s':>10} {'period':>9} {'rate max':>9} {'rate 0':>9} "
            f"{'rate π/2':>9} {'p_tip π/4':>9} {'p_tip err':>9} {'fit err':>9}")
    lines = [head, "-" * len(head)]

    def f(v, spec):
        return format(v, spec) if v is not None else "-".rjust(len(format(0.0, spec)))

    for r in rows:
        lines.append(
            f"{r['name']:6} {r['domain_factor']:4.0f} {r['h_tip']:7.4f} {r['dofs']:8d} "
            f"{r['factor_time']:7.2f} {f(r.get('orbit_time'), '8.2f')} {r['run_time']:7.2f} "
            f"{f(r.get('gnf_step_time'), '10.2f')} {f(r.get('period_error'), '+9.2e')} "
            f"{f(r.get('rate_error_max'), '9.2e')} {f(r.get('rate_error_phi0'), '+9.2e')} "
            f"{f(r.get('rate_error_phi_pi2'), '+9.2e')} {r['tip_pressure']:9.4f} "
            f"{r['tip_error']:+9.2e} {f(r.get('tip_error_fit'), '+9.2e')}")
    return "\n".join(lines)


def _figures(rows, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows2 = sorted((r for r in rows if r["dim"] == 2), key=lambda r: r["run_time"])
    rows3 = sorted((r for r in rows if r["dim"] == 3), key=lambda r: r["run_time"])
    panels = [p for p in (
        (rows2, (("period_error", "period", "o"), ("rate_error_max", "φ̇ (max over orbit)", "s"),
                 ("tip_error", "p_tip at φ = π/4", "^")),
         ((5e-3, "0.5 % target"),), 10.0, "2D ellipse r_e = 6"),
        (rows3, (("rate_error_max", "φ̇ (max over orbit)", "s"),
                 ("tip_error_p1", "p_tip at π/4, P1 vertex", "v"),
                 ("tip_error_fit", "p_tip at π/4, cap fit", "^")),
         ((5e-3, "0.5 % rate target"), (2e-2, "2 % tip target")), 180.0, "3D spheroid r_e = 6"),
    ) if p[0]]
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.6), squeeze=False)
    for ax, (rs, series, targets, t_target, title) in zip(axes[0], panels, strict=True):
        t = [r["run_time"] for r in rs]
        for key, label, marker in series:
            ax.loglog(t, [abs(r.get(key, math.nan)) for r in rs], marker=marker, label=label)
        for r in rs:
            ax.annotate(r["name"], (r["run_time"], abs(r[series[-1][0]])), fontsize=7,
                        textcoords="offset points", xytext=(3, 3))
        for level, label in targets:
            ax.axhline(level, color="grey", lw=0.8, ls="--", label=label)
        ax.axvline(t_target, color="grey", lw=0.8, ls=":", label=f"{t_target:g} s target")
        ax.set_xlabel("wall time of a whole Newtonian orbit run (mesh + unit solves + RK4), s")
        ax.set_ylabel("relative error against Jeffery")
        ax.set_title(f"{title}, simple shear: error against cost")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "bench_fibre_pareto.png", dpi=150)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    # one curve per (dimension, domain factor): along it only the mesh changes
    groups = sorted({(r["dim"], r["domain_factor"]) for r in rows})
    for dim, m in groups:
        rs = sorted((r for r in rows if (r["dim"], r["domain_factor"]) == (dim, m)),
                    key=lambda r: r["h_tip"])
        h = [r["h_tip"] for r in rs]
        line, = ax.loglog(h, [abs(r["tip_error"]) for r in rs], marker="o" if dim == 2 else "s",
                          label=f"{dim}D, R = {m:g}a: tip pressure at φ = π/4")
        ax.loglog(h, [abs(r["tip_error_fit"]) for r in rs], marker="^", ls="-.",
                  color=line.get_color(), label=f"{dim}D, R = {m:g}a: tip pressure, cap fit")
        key = "rate_error_phi_pi2" if dim == 2 else "rate_error_phi0"
        ax.loglog(h, [abs(r[key]) for r in rs], marker="x", ls="--", color=line.get_color(),
                  label=f"{dim}D, R = {m:g}a: rate error ({key[11:]})")
    ax.set_xlabel("tip element size h_tip / b")
    ax.set_ylabel("|relative error| against Jeffery")
    ax.set_title("Tip-pressure convergence (confinement included)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "bench_fibre_tip.png", dpi=150)
    plt.close(fig)


ORBIT_POWERS = (1.0, 0.5, 0.2)
"""Power indices of ``--orbits``."""


def _rung_sizes(name):
    for rung in LADDER_2D + LADDER_3D:
        if rung[0] == name:
            m, tip, surface, far, growth = rung[1:6]
            return int(name[0]), {"domain_factor": m, "h_tip": tip, "h_surface": surface,
                                  "h_far": far, "growth": growth}
    raise ValueError(f"rung: unknown {name!r}")


def orbit_study(comm, names, powers=ORBIT_POWERS, folder=None):
    """Speed against error of whole planar orbits (issue part 4): SS, r_e = 6, per rung and n.

    Each row is one fibre-scene run with ``[solver] orbit = "planar"`` (the rate at 16+
    angles, :mod:`fenicsvoid.fibre.planar`): half period, surface and tip minima, the planar
    nodes, SNES iterations, wall time of the orbit and CPU seconds of the run (max over
    ranks). Errors are against the finest rung of the same dimension and n, and at n = 1
    also against Jeffery's half period (confinement included).
    """
    import shutil
    import tempfile

    from fenicsvoid import cases, cli

    root = Path(comm.bcast(tempfile.mkdtemp(prefix="fenicsvoid-orbits-") if comm.rank == 0
                           else None, root=0)) if folder is None else Path(folder)
    rows = []
    try:
        for name in names:
            dim, sizes = _rung_sizes(name)
            for n in powers:
                fluid = ({"model": "newtonian", "viscosity": 1.0} if n == 1.0 else
                         {"model": "power_law", "consistency": 1.0, "power_index": n})
                doc = {"scene": "fibre", "title": f"orbit {name} n = {n:g}",
                       "particle": {"shape": "ellipse" if dim == 2 else "spheroid",
                                    "aspect_ratio": R_E, "semi_minor": 10e-6},
                       "fluid": fluid,
                       "solver": {**sizes, "orbit": "planar", "planar_nodes": 16,
                                  "planar_tolerance": 1e-4,
                                  "linear": LINEAR[3] if dim == 3 else "lu",
                                  "tip_error_estimate": False},
                       "output": {"figures": False}}
                cpu = time.process_time()
                summary = cli.run_case(cases.parse_case(doc), root / f"{name}_n{n:g}", comm)
                cpu = comm.allreduce(time.process_time() - cpu, op=MPI.MAX)
                rows.append({"rung": name, "dim": dim, "n": n, "dofs": summary["dofs"],
                             "half_period": summary["half_period"],
                             "pbar_surface_min": summary["pbar_surface_min"],
                             "pbar_tip_min": summary["pbar_tip_min"],
                             "planar_nodes": summary["planar_nodes"],
                             "planar_rate_error": summary["planar_rate_error"],
                             "snes_iterations": summary["snes_iterations"],
                             "orbit_time": summary["orbit_time"], "cpu": cpu})
                if comm.rank == 0:
                    print(json.dumps(rows[-1]), flush=True)
    finally:
        if folder is None and comm.rank == 0:
            shutil.rmtree(root, ignore_errors=True)
    for row in rows:
        same = [r for r in rows if r["dim"] == row["dim"] and r["n"] == row["n"]]
        finest = max(same, key=lambda r: r["dofs"])
        for key in ("half_period", "pbar_surface_min", "pbar_tip_min"):
            row[f"{key}_error"] = (None if finest is row else
                                   row[key] / finest[key] - 1.0)
        row["jeffery_half_period_error"] = (row["half_period"] / orbits.half_period(R_E) - 1.0
                                            if row["n"] == 1.0 else None)
    return rows


def _orbit_table(rows):
    def pct(v):
        return "—" if v is None else f"{100 * v:+.3f} %"

    lines = [f"{'rung':6} {'n':>4} {'DOFs':>7} {'nodes':>5} {'SNES':>5} {'orbit s':>8} "
             f"{'CPU s':>7} {'τ/2':>9} {'err τ/2':>10} {'P̄min':>8} {'err P̄min':>10} "
             f"{'vs Jeffery':>10}"]
    for r in rows:
        lines.append(f"{r['rung']:6} {r['n']:4g} {r['dofs']:7d} {r['planar_nodes']:5d} "
                     f"{r['snes_iterations'] or 0:5d} {r['orbit_time']:8.1f} {r['cpu']:7.1f} "
                     f"{r['half_period']:9.4f} {pct(r['half_period_error']):>10} "
                     f"{r['pbar_surface_min']:8.3f} {pct(r['pbar_surface_min_error']):>10} "
                     f"{pct(r['jeffery_half_period_error']):>10}")
    return "\n".join(lines)


def main(argv=None):
    """Run the ladder and write JSON + PNG (rank 0)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/bench_fibre", help="output folder")
    parser.add_argument("--quick", action="store_true", help="two 2D rungs, < 2 minutes")
    parser.add_argument("--3d", dest="three_d", action="store_true", help="coarse 3D rungs")
    parser.add_argument("--rungs", nargs="+", default=None,
                        help="run only these rungs (names from the ladders, e.g. 2d-d 3d-a)")
    parser.add_argument("--gnf-max-dofs", type=float, default=40_000,
                        help="measure the shear-thinning step only on rungs up to this size")
    parser.add_argument("--linear", default="lu", choices=stokes.LINEAR_SOLVERS,
                        help="unit-solution solver of the 3D rungs (2D always LU)")
    parser.add_argument("--petsc", nargs="+", default=[], metavar="KEY=VALUE",
                        help="linear-solver options of the unit solutions, e.g. "
                             "mat_mumps_icntl_7=5 mat_mumps_icntl_35=1")
    parser.add_argument("--tip-ladder", action="store_true",
                        help="the tip error estimate at the Table 5.2 state, n = 1, 0.5, 0.2")
    parser.add_argument("--fillet", action="store_true",
                        help="2D cylinders r_c = 6: the surface minimum as the fillet → 0")
    parser.add_argument("--orbits", nargs="+", default=None, metavar="RUNG",
                        help="whole planar SS orbits at n = 1, 0.5, 0.2 on these rungs: "
                             "speed against error")
    args = parser.parse_args(argv)
    for item in args.petsc:
        key, sep, value = item.partition("=")
        if not sep or not key:
            parser.error(f"--petsc: expected KEY=VALUE, found {item!r}")
        PETSC_OPTIONS[key] = value
    LINEAR[3] = args.linear
    comm = MPI.COMM_WORLD
    out = Path(args.out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    ladder = [r for r in LADDER_2D if not args.quick or r[0] in QUICK_2D]
    ladder_3d = LADDER_3D if args.three_d else []
    if args.rungs is not None:
        known = {r[0] for r in LADDER_2D + LADDER_3D}
        unknown = sorted(set(args.rungs) - known)
        if unknown:
            parser.error(f"--rungs: unknown {unknown}; expected names from {sorted(known)}")
        ladder = [r for r in LADDER_2D if r[0] in args.rungs]
        ladder_3d = [r for r in LADDER_3D if r[0] in args.rungs]
    if args.fillet:
        study = fillet_study(comm)
        if comm.rank == 0:
            print(_fillet_table(study), flush=True)
            (out / "bench_fibre_fillet.json").write_text(json.dumps(
                {"ranks": comm.size, "load_average": os.getloadavg(), **study}, indent=2))
        if args.rungs is None and not args.quick and not args.three_d and not args.tip_ladder:
            return
    if args.orbits:
        known = {r[0] for r in LADDER_2D + LADDER_3D}
        unknown = sorted(set(args.orbits) - known)
        if unknown:
            parser.error(f"--orbits: unknown {unknown}; expected names from {sorted(known)}")
        study = orbit_study(comm, args.orbits)
        if comm.rank == 0:
            print(_orbit_table(study), flush=True)
            (out / "bench_fibre_orbits.json").write_text(json.dumps(
                {"ranks": comm.size, "load_average": os.getloadavg(), "rows": study},
                indent=2))
        if args.rungs is None and not args.quick and not args.three_d and not args.tip_ladder:
            return
    if args.tip_ladder:
        tips = [tip_ladder(comm, n) for n in TIP_LADDER_N]
        if comm.rank == 0:
            print(_tip_table(tips), flush=True)
            (out / "bench_fibre_tip_ladder.json").write_text(json.dumps(
                {"ranks": comm.size, "load_average": os.getloadavg(), "rows": tips}, indent=2))
        if args.rungs is None and not args.quick and not args.three_d:
            return
    rows = []
    for rung in ladder:
        rows.append(rung_2d(comm, *rung, gnf_max_dofs=args.gnf_max_dofs))
        if comm.rank == 0:
            print(_table(rows[-1:]).splitlines()[-1], flush=True)
    if ladder_3d:
        for rung in ladder_3d:
            rows.append(rung_3d(comm, *rung, gnf_max_dofs=args.gnf_max_dofs))
            if comm.rank == 0:
                print(json.dumps(rows[-1]), flush=True)
    if comm.rank == 0 and rows:
        print(_table(rows))
        doc = {"ranks": comm.size, "petsc_options": PETSC_OPTIONS, "linear": LINEAR,
               "dolfinx": ".".join(map(str, compat.dolfinx_version())),
               "python": platform.python_version(), "machine": platform.machine(),
               "cpus": os.cpu_count(), "load_average": os.getloadavg(), "dt": DT,
               "aspect_ratio": R_E, "jeffery_period": orbits.tumbling_period(R_E),
               "rungs": rows}
        (out / "bench_fibre.json").write_text(json.dumps(doc, indent=2))
        _figures(rows, out)


if __name__ == "__main__":
    main()
