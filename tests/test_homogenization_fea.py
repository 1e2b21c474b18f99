# SPDX-License-Identifier: MIT
"""Periodic-RVE FE homogenization against exact results (spec 04 §6 V1–V3, V5, V6, V8, V9).

Small voxel RVEs (4³–20³) under ``mpirun -n 2``. "Exact" cases use LU (MUMPS): the FE solution is
then exact up to rounding, and the tolerance 1e-9 relative covers the rounding of a few-thousand
-dof system with a stiffness contrast of 90 (cond ~1e6, so ~1e-16·1e6 with a safety of 10³).
"""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid.homogenization import bounds, effective, generator, laminates, tensors
from fenicsvoid.homogenization.conduction import solve_conduction
from fenicsvoid.homogenization.elasticity import ElasticPhase, soft_void, solve_mechanics
from fenicsvoid.homogenization.periodic import expected_slave_count, periodic_space
from fenicsvoid.homogenization.voxel_mesh import voxel_mesh

# Table 4.1 (spec 04 §1)
MATRIX = ElasticPhase.isotropic(2.55e9, 0.35, 90.1e-6)
FIBRE = ElasticPhase.isotropic(230e9, 0.20, -0.61e-6)
KAPPA_M, KAPPA_F = 0.175, 3.06
EXACT = 1e-9  # see the module docstring


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max()


def _random_labels(shape, seed, n_phases=3):
    return np.random.default_rng(seed).integers(0, n_phases, size=shape).astype(np.int32)


@pytest.mark.parametrize("shape", [(4, 4, 4), (5, 4, 3)])
def test_slave_count(shape):
    """Corners and edges constrained once: bs·((nx+1)(ny+1)(nz+1) − nx·ny·nz) slaves (§7)."""
    from fenicsvoid import compat

    vm = voxel_mesh(MPI.COMM_WORLD, np.zeros(shape, np.int32))
    for bs, V in ((3, compat.function_space(vm.mesh, 1, shape=(3,))),
                  (1, compat.function_space(vm.mesh, 1))):
        space = periodic_space(V, vm.lengths, vm.shape)
        assert space.slaves == expected_slave_count(shape, bs)
    assert expected_slave_count((8, 8, 8), 3) == 651  # the spec's number for N = 8 (§7)


def test_too_small_rve_raises():
    vm = voxel_mesh(MPI.COMM_WORLD, np.zeros((2, 4, 4), np.int32))
    with pytest.raises(ValueError, match="at least 3 cells per axis"):
        solve_conduction(vm, [1.0])


@pytest.mark.parametrize("shape", [(4, 4, 4), (5, 4, 3)])
def test_homogeneous_rve_exact(shape):
    """V1: a single-phase RVE returns the phase's C, α and κ."""
    vm = voxel_mesh(MPI.COMM_WORLD, np.zeros(shape, np.int32))
    mech = solve_mechanics(vm, [MATRIX], method="lu")
    fit = effective.fit_stiffness(mech.stress, mech.strain)
    assert _rel(fit["C_full"], MATRIX.stiffness) < EXACT
    assert _rel(fit["C"], MATRIX.stiffness) < EXACT
    assert np.nanmin(fit["R2"]) > 1 - EXACT
    alpha6, _ = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, fit["C"])
    assert _rel(alpha6, [90.1e-6] * 3 + [0] * 3) < EXACT
    cond = solve_conduction(vm, [KAPPA_M], method="lu")
    kappa, _ = effective.conductivity_from_flux(cond.flux, cond.gradient)
    assert _rel(kappa, KAPPA_M * np.eye(3)) < EXACT


def test_homogeneous_rve_iterative():
    """V1 with CG + GAMG at rtol 1e-10: ≤ 1e-8 relative (spec 04 §6)."""
    vm = voxel_mesh(MPI.COMM_WORLD, np.zeros((6, 6, 6), np.int32))
    mech = solve_mechanics(vm, [MATRIX], method="cg", rtol=1e-10)
    assert mech.method == "cg"
    assert _rel(effective.fit_stiffness(mech.stress, mech.strain)["C_full"],
                MATRIX.stiffness) < 1e-8


def _gather_periodicity(u, lengths, h, bs):
    """Largest jump of a fluctuation field between periodic images (all ranks, on rank 0)."""
    V = u.function_space
    n = V.dofmap.index_map.size_local
    X = V.tabulate_dof_coordinates()[:n]
    U = u.x.array[:n * bs].reshape(n, bs)
    comm = V.mesh.comm
    X, U = comm.gather(X, root=0), comm.gather(U, root=0)
    jump = None
    if comm.rank == 0:
        X, U = np.concatenate(X), np.concatenate(U)
        keys = np.mod(np.round(X / h), np.round(lengths / h))
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        ref = np.zeros((inverse.max() + 1, bs))
        ref[inverse] = U
        jump = float(np.abs(U - ref[inverse]).max())
        assert len(X) == np.prod(np.round(lengths / h) + 1)
    return comm.bcast(jump, root=0)


def test_periodicity_and_hill_mandel():
    """V2 on a random 3-phase RVE: ũ periodic, ⟨ε⟩ = ε̂, ⟨σ:ε⟩ = ⟨σ⟩:⟨ε⟩, all to 1e-10."""
    shape = (6, 5, 4)
    vm = voxel_mesh(MPI.COMM_WORLD, _random_labels(shape, 1))
    phases = [MATRIX, FIBRE, soft_void(MATRIX, 1e-4)]
    mech = solve_mechanics(vm, phases, method="lu", keep_fields=True, diagnostics=True)
    u = mech.fields["fluctuation_11"]
    scale = 0.25 * vm.lengths.max()  # |ε̂·x| on the RVE
    assert _gather_periodicity(u, vm.lengths, vm.h, 3) < 1e-10 * scale
    assert np.abs(mech.strain - 0.25 * np.eye(6)).max() < 1e-10 * 0.25
    assert np.abs(mech.thermal_strain).max() < 1e-10 * 0.25
    work = np.einsum("ij,ij->j", mech.stress, mech.strain)
    assert np.abs(mech.energy[:6] - work).max() < 1e-10 * np.abs(work).max()
    assert abs(mech.energy[6] - mech.thermal_stress @ mech.thermal_strain) \
        < 1e-10 * np.abs(work).max()
    cond = solve_conduction(vm, [KAPPA_M, KAPPA_F, 1e-4 * KAPPA_M], method="lu",
                            diagnostics=True)
    work = np.einsum("ij,ij->j", cond.flux, cond.gradient)
    assert np.abs(cond.gradient - 100.0 * np.eye(3)).max() < 1e-10 * 100
    assert np.abs(cond.energy - work).max() < 1e-10 * np.abs(work).max()


@pytest.mark.parametrize("cell, degree", [("hexahedron", 1), ("tetrahedron", 1),
                                          ("tetrahedron", 2)])
def test_laminate_exact(cell, degree):
    """V3: layers normal to x3 on voxel planes; Q1, P1 and P2 represent the piecewise-linear
    solution (the tetrahedra of a voxel have faces on the voxel planes)."""
    layers = [0, 1, 1, 0, 0]
    labels = generator.laminate((3, 4, 5), layers, axis=2)
    c = np.array([3, 2]) / 5
    vm = voxel_mesh(MPI.COMM_WORLD, labels.astype(np.int32), cell=cell)
    # a transversely isotropic fibre phase with its axis along x1 makes the test anisotropic
    fibre_ti = tensors.transversely_isotropic_stiffness(230e9, 15e9, 24e9, 0.2, 0.3, axis=0)
    mech = solve_mechanics(vm, [MATRIX, ElasticPhase(fibre_ti, FIBRE.cte)], method="lu",
                           degree=degree)
    exact = laminates.laminate_stiffness(c, [MATRIX.stiffness, fibre_ti], normal=2)
    full = effective.fit_stiffness(mech.stress, mech.strain)["C_full"]
    assert _rel(full, exact) < EXACT
    cond = solve_conduction(vm, [KAPPA_M, KAPPA_F], method="lu", degree=degree)
    kappa, _ = effective.conductivity_from_flux(cond.flux, cond.gradient)
    assert _rel(kappa, laminates.laminate_conductivity(c, [KAPPA_M, KAPPA_F])) < EXACT


def test_levin_and_bounds():
    """V4 Levin's relation (exact at the discrete level) and V7 bounds, random 2-phase RVE."""
    labels = _random_labels((5, 5, 5), 7, n_phases=2)
    vm = voxel_mesh(MPI.COMM_WORLD, labels)
    c = np.bincount(labels.ravel(), minlength=2) / labels.size
    mech = solve_mechanics(vm, [MATRIX, FIBRE], method="lu")
    fit = effective.fit_stiffness(mech.stress, mech.strain)
    S_full = np.linalg.inv(tensors.voigt_to_mandel(fit["C_full"]))
    S_full_voigt = tensors.mandel_to_compliance_voigt(S_full)
    _, alpha = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, fit["C_full"])
    K = [tensors.isotropic_moduli(p.stiffness)[0] for p in (MATRIX, FIBRE)]
    levin = effective.levin_cte(c, K, [90.1e-6, -0.61e-6], S_full_voigt)
    assert _rel(alpha, levin) < EXACT
    # V7: Mandel <C> − C_eff and <S> − S_eff positive semidefinite (rigorous)
    M = [tensors.voigt_to_mandel(p.stiffness) for p in (MATRIX, FIBRE)]
    C_eff = tensors.voigt_to_mandel(fit["C_full"])
    voigt = c[0] * M[0] + c[1] * M[1]
    reuss_s = c[0] * np.linalg.inv(M[0]) + c[1] * np.linalg.inv(M[1])
    tol = EXACT * np.abs(voigt).max()
    assert np.linalg.eigvalsh(voigt - C_eff).min() > -tol
    assert np.linalg.eigvalsh(reuss_s - S_full).min() > -EXACT * np.abs(reuss_s).max()
    cond = solve_conduction(vm, [KAPPA_M, KAPPA_F], method="lu")
    kappa, asym = effective.conductivity_from_flux(cond.flux, cond.gradient)
    assert asym < EXACT
    eig = np.linalg.eigvalsh(kappa)
    assert eig.min() >= 1 / (c @ [1 / KAPPA_M, 1 / KAPPA_F]) * (1 - EXACT)
    assert eig.max() <= (c @ [KAPPA_M, KAPPA_F]) * (1 + EXACT)


def test_porous_cte_equals_matrix():
    """V5: single-phase RVE with soft voids (option A, α_v = α_m) has α_eff = α_m I exactly."""
    labels = np.random.default_rng(3).random((5, 4, 4)) < 0.2
    vm = voxel_mesh(MPI.COMM_WORLD, labels.astype(np.int32))
    mech = solve_mechanics(vm, [MATRIX, soft_void(MATRIX, 1e-4)], method="lu")
    fit = effective.fit_stiffness(mech.stress, mech.strain)
    alpha6, _ = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, fit["C_full"])
    assert _rel(alpha6, [90.1e-6] * 3 + [0] * 3) < EXACT


def test_continuous_fibre_conductivity():
    """V6: square prism along x1: κ11 = c κ_f + (1 − c) κ_m with the voxel-counted c."""
    labels = generator.fibre_prism((4, 8, 8), 3, axis=0)
    c = labels.mean()
    vm = voxel_mesh(MPI.COMM_WORLD, labels.astype(np.int32))
    cond = solve_conduction(vm, [KAPPA_M, KAPPA_F], method="cg", rtol=1e-12)
    kappa, _ = effective.conductivity_from_flux(cond.flux, cond.gradient)
    assert abs(kappa[0, 0] - (c * KAPPA_F + (1 - c) * KAPPA_M)) < 1e-9 * KAPPA_F
    assert kappa[1, 1] == pytest.approx(kappa[2, 2], rel=1e-9)  # square-prism symmetry


def test_serial_equals_parallel():
    """The same RVE on one rank (COMM_SELF) and on all ranks gives the same C, α and κ.

    All ranks first, so that the forms are compiled once, collectively: on COMM_SELF first both
    ranks compile the same forms into one JIT cache at the same time, and on a heavily loaded
    machine one rank once failed there (suspected cache race, not reproduced)."""
    labels = _random_labels((4, 5, 6), 11)
    phases = [MATRIX, FIBRE, soft_void(MATRIX, 1e-4)]
    results = []
    for comm in (MPI.COMM_WORLD, MPI.COMM_SELF):
        vm = voxel_mesh(comm, labels)
        mech = solve_mechanics(vm, phases, method="lu")
        cond = solve_conduction(vm, [KAPPA_M, KAPPA_F, 1e-4 * KAPPA_M], method="lu")
        results.append((mech.stress, mech.thermal_stress, cond.flux))
    for parallel, serial in zip(*results, strict=True):
        assert _rel(parallel, serial) < EXACT


def test_sphere_conductivity_against_maxwell_garnett():
    """V8/V9 conduction: a centred sphere (c = 0.1, r = 8.1 voxels at 28³).

    HS bounds are rigorous; Maxwell–Garnett (= HS lower bound for κ_i > κ_m) within the spec's
    2 % (V9, for ≥ 8 voxels per radius; at 20³, r = 5.8, the FE is +3.0 % above it).
    """
    n = 28
    labels = generator.centred_sphere(n, 0.1)
    c = labels.mean()
    vm = voxel_mesh(MPI.COMM_WORLD, labels.astype(np.int32))
    cond = solve_conduction(vm, [KAPPA_M, KAPPA_F], method="cg", rtol=1e-10)
    kappa, _ = effective.conductivity_from_flux(cond.flux, cond.gradient)
    k_eff = np.trace(kappa) / 3
    lower, upper = bounds.hashin_shtrikman_conductivity([1 - c, c], [KAPPA_M, KAPPA_F])
    assert lower <= k_eff <= upper
    assert k_eff == pytest.approx(bounds.maxwell_garnett(KAPPA_M, KAPPA_F, c), rel=0.02)
    assert np.abs(kappa - k_eff * np.eye(3)).max() < 1e-8 * k_eff  # cubic symmetry


def test_dilute_sphere_elasticity():
    """V9 elasticity: centred sphere c = 0.1 at 12³ (r = 3.5 voxels) against the MT closed form.

    K is within the spec's 2 %. G is over-predicted on coarse voxel spheres (spec §7: +5.9 % at
    16³, +1.6 % at 64³, staircase + Q1 stiffness); at 12³ it is checked to lie above the MT value
    (the HS lower bound for a stiff inclusion: the exact cubic array lies above it, and the
    displacement FE solution above the exact one) and within 8 % of it.
    """
    n = 12
    labels = generator.centred_sphere(n, 0.1)
    c = labels.mean()
    vm = voxel_mesh(MPI.COMM_WORLD, labels.astype(np.int32))
    mech = solve_mechanics(vm, [MATRIX, FIBRE], method="cg", rtol=1e-10)
    fit = effective.fit_stiffness(mech.stress, mech.strain)
    mag = effective.scalar_magnitudes(fit["C_full"])
    Km, Gm = tensors.isotropic_moduli(MATRIX.stiffness)
    Ki, Gi = tensors.isotropic_moduli(FIBRE.stiffness)
    K_mt, G_mt = bounds.dilute_spheres(Km, Gm, Ki, Gi, c)
    assert mag["K"] == pytest.approx(K_mt, rel=0.02)
    assert G_mt < mag["G"] < 1.08 * G_mt


def test_generator_fractions_and_wrapping():
    """RSA reaches the target fractions; fibres crossing a face re-enter on the opposite one."""
    a = np.diag([0.1, 0.1, 0.8])
    p = generator.GeneratorParameters(shape=(24, 24, 24), fibre_fraction=0.08, aspect_ratio=6,
                                      orientation=tuple(map(tuple, a)), void_fraction=0.05,
                                      void_diameter=4, void_tip_fraction=0.5, seed=2)
    m = generator.generate(p)
    n = m.labels.size
    fibre_volume = np.pi * 2.5 ** 2 * 30  # the largest fibre: one overshoot at most
    assert 0.08 <= m.volume_fractions["fibre"] < 0.08 + 1.5 * fibre_volume / n
    assert 0.05 <= m.volume_fractions["void"] < 0.05 + 1.5 * (4 / 3 * np.pi * 2 ** 3) / n
    crossing = np.any(m.labels[0] == 1) or np.any(m.labels[:, 0] == 1) \
        or np.any(m.labels[:, :, 0] == 1)
    assert crossing  # 8 % of fibres of length 30 in a 24³ box: some cross a face
    # the same seed gives the same microstructure
    assert np.array_equal(generator.generate(p).labels, m.labels)


def test_orientation_sampler_matches_tensor():
    """The direction sampler's second moment equals a_ij (Monte-Carlo error ~ 1/√n)."""
    a = np.array([[0.32, 0.04, 0.12], [0.04, 0.17, -0.02], [0.12, -0.02, 0.51]])
    draw = generator.orientation_sampler(a, np.random.default_rng(0))
    p = draw(100000)
    assert np.allclose(np.linalg.norm(p, axis=1), 1.0)
    assert np.abs(p.T @ p / len(p) - a).max() < 0.01  # 3/√1e5 ≈ 0.009


def test_generator_jams_loudly():
    p = generator.GeneratorParameters(shape=(8, 8, 8), fibre_fraction=0.9, aspect_ratio=1.0,
                                      fibre_diameter=3, max_attempts=50)
    with pytest.raises(RuntimeError, match="jammed"):
        generator.generate(p)
    with pytest.raises(ValueError, match="orientation"):
        generator.GeneratorParameters(orientation=((1, 0, 0), (0, 1, 0), (0, 0, 1)))
