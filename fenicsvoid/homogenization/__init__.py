# SPDX-License-Identifier: MIT
"""Effective thermo-mechanical properties of short-fibre composites (spec 04, issue 7).

Two routes to the same quantities:

* analytical mean-field homogenisation, numpy only: tensor notation (:mod:`.tensors`), the Eshelby
  and depolarisation tensors of spheroids (:mod:`.eshelby`), the multiphase Mori–Tanaka–Benveniste
  model with length and orientation averaging (:mod:`.mori_tanaka`), bounds and dilute closed forms
  (:mod:`.bounds`) and the post-processing of averaged fields (:mod:`.effective`: constrained least
  squares for ``C_eff``, engineering constants, CTE, conductivity, density, scalar magnitudes);
* periodic-RVE finite-element homogenisation with dolfinx + dolfinx_mpc (voxel meshes, periodic
  constraints, elasticity, conduction, generator and the ``rve`` scene).

Conventions (spec 04 §0): Voigt order 11, 22, 33, 23, 13, 12 with engineering shear strains at the
I/O edges; all tensor algebra on ``(..., 3, 3, 3, 3)`` arrays or in Mandel notation.
"""
