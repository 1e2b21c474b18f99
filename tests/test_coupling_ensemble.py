# SPDX-License-Identifier: MIT
"""Ensembles over MPI sub-communicators: serial equals 2 ranks (DESIGN "MPI", issue 6)."""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid.coupling import analytic_flows as af
from fenicsvoid.coupling import ensemble
from fenicsvoid.coupling import pressure_bounds as pb
from fenicsvoid.coupling import streamlines as sl
from fenicsvoid.fibre import geometry

COARSE = geometry.MeshSizes(tip=0.05, surface=0.2, far=1.0, growth=0.3)


@pytest.fixture(scope="module")
def lines():
    # a deposition-like turning flow with Zones 1 and 2 on the way (spec 07 §2.3)
    flow = af.LinearFlow.stagnation(2.0, ((0.5e-3, 2e-3), (1.5e-3, 2e-3)), 4e-3,
                                    capillary_entrance_y=1.5e-3, nozzle_exit_y=0.6e-3,
                                    bounds=((0.0, 1.0), (0.0, 1.0)), pressure=1e5)
    return sl.streamlines(flow, 4)


def _same(a, b, rtol):
    for ha, hb in zip(a, b, strict=True):
        assert ha.label == hb.label
        np.testing.assert_allclose(ha.theta, hb.theta, rtol=rtol, atol=rtol)
        np.testing.assert_allclose(ha.p_min, hb.p_min, rtol=rtol)
        np.testing.assert_allclose(ha.p_tip, hb.p_tip, rtol=rtol)


@pytest.mark.parametrize("fidelity", ["jeffery", "fea"])
def test_serial_equals_parallel(lines, fidelity):
    """Split over all ranks vs one serial run per rank: the same numbers (to rounding)."""
    kw = {"fidelity": fidelity, "viscosity": 817.0, "theta0": np.linspace(-1.5, 1.5, 5),
          "sizes": COARSE}
    par, _ = ensemble.fibre_ensemble(lines, MPI.COMM_WORLD, **kw)
    ser, _ = ensemble.fibre_ensemble(lines, MPI.COMM_SELF, **kw)
    assert [h.label for h in par] == [ln.label for ln in lines]
    # a group of one rank runs the serial mesh and factorisation: equal up to rounding
    _same(par, ser, 1e-10)
    if fidelity == "fea" and MPI.COMM_WORLD.size > 1:
        # one group over all ranks: the mesh is distributed; equal to the direct solver's
        # rounding (MUMPS, condition ~1e8 at these sizes)
        one, _ = ensemble.fibre_ensemble(lines, MPI.COMM_WORLD, n_groups=1, **kw)
        _same(one, ser, 1e-7)


def test_feature_labels_and_bounds_on_the_ensemble(lines):
    hists, _ = ensemble.fibre_ensemble(lines, MPI.COMM_WORLD, viscosity=817.0,
                                       labels={"psi1", "psi_c"})
    assert [h.label for h in hists] == ["psi1", "psi_c"]
    line = {ln.label: ln for ln in lines}["psi_c"]
    hist = hists[1]
    locs = pb.location_extremes(hist, line, capillary_width=3.17e-3)
    A, B = pb.windows(hist, line, capillary_width=3.17e-3)
    # window A starts at the inlet; window B starts at Zone 2 and runs to the end (no Zone 3)
    assert A[0] and not A[-1] and B[-1] and not B[0]
    assert locs["loc1"]["dp_min"].shape == (13,)
    rel = pb.relative_orientation(hist, line)
    assert rel["zone3"] is None and rel["zone1"].shape == (13,)
    # stretching along x: alignment with the streamline grows from Zone 1 to Zone 2
    assert np.median(np.abs(rel["zone2"])) < np.median(np.abs(rel["zone1"]))
    x, frac = pb.risk_map(hists, [lines[0], line], 1e5 - 1.0)
    assert x.shape == (len(frac), 2) and 0.0 <= frac.min() <= frac.max() <= 1.0


def test_ensemble_errors(lines):
    with pytest.raises(ValueError, match="fidelity"):
        ensemble.fibre_ensemble(lines, MPI.COMM_WORLD, fidelity="magic", viscosity=1.0)
    with pytest.raises(ValueError, match="law"):
        ensemble.fibre_ensemble(lines, MPI.COMM_WORLD, fidelity="fea_gnf")
    with pytest.raises(ValueError, match="n_groups"):
        ensemble.split(MPI.COMM_WORLD, MPI.COMM_WORLD.size + 1)
