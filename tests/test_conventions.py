"""summary.json states its conventions (fenicsvoid.conventions), and they are the code's."""

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli, conventions, kinematics
from fenicsvoid.homogenization import tensors

COMM = MPI.COMM_WORLD


def test_the_stated_voigt_order_and_shear_scaling_are_those_of_the_stiffness():
    """Transversely isotropic about x1: the 23 entry is the transverse shear modulus G23 =
    E_T / (2 (1 + ν_T)) and the 13 and 12 entries the axial G_A, with engineering shears
    (σ23 = G23 γ23: C44 = G, not 2G)."""
    assert conventions.VOIGT_ORDER == ["11", "22", "33", "23", "13", "12"]
    E_A, E_T, G_A, nu_A, nu_T = 230e9, 15e9, 24e9, 0.2, 0.49
    C = tensors.transversely_isotropic_stiffness(E_A, E_T, G_A, nu_A, nu_T, axis=0)
    at = {pair: k for k, pair in enumerate(conventions.VOIGT_ORDER)}
    assert C[at["23"], at["23"]] == pytest.approx(E_T / (2 * (1 + nu_T)), rel=1e-12)
    assert C[at["13"], at["13"]] == pytest.approx(G_A, rel=1e-12)
    assert C[at["12"], at["12"]] == pytest.approx(G_A, rel=1e-12)
    ec = tensors.engineering_constants(C)
    assert ec["E1"] == pytest.approx(E_A, rel=1e-12) and ec["nu12"] == pytest.approx(nu_A)


@pytest.mark.parametrize("path", sorted(cases.bundled_folder().glob("*.toml")),
                         ids=lambda p: p.stem)
def test_every_bundled_case_states_its_frame(path):
    if path.stem.startswith("microct_whole") or path.stem.startswith("rve"):
        case = cases.parse_case(cases.read_document(path), path)  # no volume read here
    else:
        case = cases.load_case(path)
    doc = conventions.of_case(case)
    assert isinstance(doc, dict) and doc["frame"]
    if case.scene == "rve":
        assert doc["voigt_order"] == conventions.VOIGT_ORDER
    if case.scene == "orientation":
        assert doc["frame"] == case.flow.frame


def test_a_run_writes_its_conventions(tmp_path_factory):
    path = tmp_path_factory.mktemp("conv") if COMM.rank == 0 else None
    folder = Path(COMM.bcast(str(path) if path else None, root=0))
    base = cases.bundled_folder() / "orientation_ft_shear.toml"
    doc = cases.read_document(base)
    doc["flow"]["frame"] = "field"
    summary = cli.run_case(cases.parse_case(doc, base), folder / "out", COMM)
    conv = summary["conventions"]
    assert conv["frame"] == "field" and conv["rotation_to_field"] is None
    doc["flow"]["frame"] = "dissertation"
    summary = cli.run_case(cases.parse_case(doc, base), folder / "out", COMM)
    R = np.array(summary["conventions"]["rotation_to_field"])
    # the stated rotation takes the reported (dissertation) shear to the field's v1 = γ̇ x2
    L = kinematics.velocity_gradient("SS")
    assert np.array_equal(R @ L @ R.T, kinematics.velocity_gradient("SS", frame="field"))
