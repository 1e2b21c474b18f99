# SPDX-License-Identifier: MIT
"""The ``scene = "rve"`` driver: case files, the summary contract, exit status 2 for bad input."""

import json
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli
from fenicsvoid.homogenization import generator, tensors
from fenicsvoid.homogenization.scene import CONTRACT

ENGINEERING = {"E1", "E2", "E3", "G12", "G13", "G23", "nu12", "nu13", "nu23"}
MATRIX = {"E": 2.55e9, "nu": 0.35, "cte": 90.1e-6, "conductivity": 0.175, "density": 1050.0,
          "specific_heat": 1865.0}
FIBRE = {"E": 230e9, "nu": 0.2, "cte": -0.61e-6, "conductivity": 3.06, "density": 1760.0,
         "specific_heat": 777.0}


def _shared_dir(tmp_path_factory, name):
    """One folder for all ranks (rank 0 creates it)."""
    path = tmp_path_factory.mktemp(name) if MPI.COMM_WORLD.rank == 0 else None
    return Path(MPI.COMM_WORLD.bcast(str(path) if path else None, root=0))


def _write(folder, name, text):
    path = folder / name
    if MPI.COMM_WORLD.rank == 0:
        path.write_text(text)
    MPI.COMM_WORLD.Barrier()
    return path


def _toml_table(name, values):
    return f"[{name}]\n" + "".join(f"{k} = {v!r}\n" for k, v in values.items())


@pytest.fixture(scope="module")
def laminate_case(tmp_path_factory):
    """A 3-phase laminate (labels 5 = matrix, 7 = fibre, 9 = void) in a labels file."""
    folder = _shared_dir(tmp_path_factory, "rve_laminate")
    labels = generator.laminate((3, 3, 6), [5, 7, 7, 5, 9, 5], axis=2).astype(np.int16)
    if MPI.COMM_WORLD.rank == 0:
        np.save(folder / "labels.npy", labels)
    text = ('scene = "rve"\ntitle = "laminate"\n[microstructure]\nvoxels = "labels.npy"\n'
            'labels = { 5 = "matrix", 7 = "fibre", 9 = "void" }\n'
            "orientation = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\n"
            "aspect_ratio = 10.0\n"
            + _toml_table("materials.matrix", MATRIX) + _toml_table("materials.fibre", FIBRE)
            + '[solver]\nmethod = "lu"\n[output]\nfigures = true\n')
    return _write(folder, "laminate.toml", text), folder


def test_laminate_case_summary(laminate_case):
    """The contract keys, and values that follow from the laminate's exact solution."""
    path, folder = laminate_case
    case = cases.load_case(path)
    doc = cli.run_case(case, folder / "out", MPI.COMM_WORLD)
    for key in CONTRACT:
        assert key in doc and key in doc["units"]
    assert set(doc["engineering_constants"]) == ENGINEERING
    # the run's stages (progress lines and summary.json), nested ones named outer / inner
    assert list(doc["stage_times"]) == ["microstructure", "voxel mesh of 3 × 3 × 6 voxels",
                                        "elasticity: six strains and ΔT",
                                        "conduction: three gradients", "Mori–Tanaka"]
    assert sum(doc["stage_times"].values()) <= doc["wall_time"]
    for key in ("C_eff", "engineering_constants", "cte", "conductivity", "density",
                "specific_heat"):
        assert key in doc["mori_tanaka"]
    c = {"matrix": 3 / 6, "fibre": 2 / 6, "void": 1 / 6}
    assert doc["volume_fractions"] == pytest.approx(c, abs=1e-15)
    # eq. 4.52 with ρ_void = 0; E14 mass-weighted c_p
    rho = c["matrix"] * 1050.0 + c["fibre"] * 1760.0
    assert doc["density"] == pytest.approx(rho, rel=1e-14)
    cp = (c["matrix"] * 1050.0 * 1865.0 + c["fibre"] * 1760.0 * 777.0) / rho
    assert doc["specific_heat"] == pytest.approx(cp, rel=1e-14)
    # conductivity: series along x3, parallel in-plane (V3), with the soft void κ_v = 1e-4 κ_m
    k = np.array([0.175, 3.06, 1e-4 * 0.175])
    f = np.array([c["matrix"], c["fibre"], c["void"]])
    kappa = np.array(doc["conductivity"])
    assert kappa[0, 0] == pytest.approx(f @ k, rel=1e-9)
    assert kappa[2, 2] == pytest.approx(1 / (f @ (1 / k)), rel=1e-9)
    # the dofs of a 3×3×6 Q1 mesh: 3·4·4·7 displacement dofs, 3·(4·4·7 − 3·3·6) slaves
    assert doc["dofs"]["displacement"] == 3 * 4 * 4 * 7
    assert doc["dofs"]["slaves_displacement"] == 3 * (4 * 4 * 7 - 3 * 3 * 6)
    # the summary on disk is the returned document
    if MPI.COMM_WORLD.rank == 0:
        on_disk = json.loads((folder / "out" / "summary.json").read_text())
        assert on_disk["C_eff"] == doc["C_eff"]
        for name in ("microstructure.png", "stress_slice.png", "fea_vs_mori_tanaka.png"):
            assert (folder / "out" / name).stat().st_size > 1000
    # engineering constants are those of the fitted C_eff (eq. 4.21)
    ec = tensors.engineering_constants(np.array(doc["C_eff"]))
    assert all(doc["engineering_constants"][k] == pytest.approx(v, rel=1e-12)
               for k, v in ec.items())


def test_generated_case_runs(tmp_path_factory):
    """A small generated RVE with voids, the void-free comparison and 2³ sub-volumes."""
    folder = _shared_dir(tmp_path_factory, "rve_generated")
    text = ('scene = "rve"\n[microstructure]\nvoid_free = true\nsubvolumes = 2\n'
            "[generator]\nshape = [8, 8, 8]\nfibre_fraction = 0.08\nfibre_diameter = 4.2e-6\n"
            "aspect_ratio = 3.0\nvoid_fraction = 0.05\nvoid_diameter = 4.2e-6\nseed = 3\n"
            '[solver]\nmethod = "lu"\n[output]\nfigures = false\n')
    case = cases.load_case(_write(folder, "gen.toml", text))
    doc = cli.run_case(case, folder / "out", MPI.COMM_WORLD)
    vf = doc["volume_fractions"]
    assert vf["fibre"] >= 0.08 and vf["void"] >= 0.05
    # voids lower every modulus; the void-free RVE has the same fibres (spec 04 §2.1 [impl])
    porous = np.diag(np.array(doc["C_eff"]))
    solid = np.diag(np.array(doc["void_free"]["C_eff"]))
    assert np.all(solid > porous)
    assert doc["void_free"]["volume_fractions"]["fibre"] == vf["fibre"]
    sub = doc["subvolumes"]
    assert sub["count"] == 8 and sub["xi_E_eff"] > 0
    # generated fibres feed Mori–Tanaka (a_ij of the placed fibres, the fixed aspect ratio)
    assert doc["mori_tanaka"] is not None
    # Voigt bound on the Hill Young's modulus: E_eff ≤ Σ θ_r E_r (void E_v = 1e-4 E_m)
    mag = doc["magnitudes"]
    assert 0 < mag["E"] < 230e9 * vf["fibre"] + 2.55e9 * (vf["matrix"] + 1e-4 * vf["void"])


@pytest.mark.parametrize("mutation, key", [
    ({"labels": '{ 5 = "matrix", 7 = "fibre" }'}, "[microstructure] labels"),
    ({"labels": '{ 5 = "matrix", 7 = "glass", 9 = "void" }'}, "[microstructure] labels.7"),
    ({"extra": "[generator]\nshape = [4, 4, 4]\n"}, "[microstructure] voxels"),
    ({"extra": "[materials.matrix]\nE = 1e9\nnu = 0.3\n"}, "[materials] matrix.E"),
    ({"extra": "[materials.matrix]\nEE = 1e9\n"}, "[materials] matrix.EE"),
    ({"extra": '[solver]\nmethod = "gmres"\n'}, "[solver] method"),
    ({"subvolumes": "2"}, "[microstructure] subvolumes"),
])
def test_bad_case_exits_2(laminate_case, mutation, key, capsys):
    """A bad rve case exits with status 2 naming file and key, and writes nothing."""
    path, folder = laminate_case
    labels = mutation.get("labels", '{ 5 = "matrix", 7 = "fibre", 9 = "void" }')
    text = ('scene = "rve"\n[microstructure]\nvoxels = "labels.npy"\n'
            f"labels = {labels}\n")
    if "subvolumes" in mutation:
        text += f"subvolumes = {mutation['subvolumes']}\n"
    text += mutation.get("extra", "")
    name = "".join(ch if ch.isalnum() else "_" for ch in key)  # the same on every rank
    bad = _write(folder, f"bad_{name}.toml", text)
    out = folder / f"bad_out_{name}"
    status = cli.main(["run", str(bad), "--out", str(out)])
    assert status == 2
    err = capsys.readouterr().err
    if MPI.COMM_WORLD.rank == 0:  # rank 0 prints the one line; the others stay silent
        assert key in err and str(bad) in err and err.count("\n") == 1
    else:
        assert err == ""
    assert not out.exists()


def test_bundled_rve_cases_are_valid():
    """Every cases/rve_*.toml validates."""
    root = Path(__file__).resolve().parent.parent / "cases"
    files = sorted(root.glob("rve_*.toml"))
    assert files
    for path in files:
        assert cases.load_case(path).scene == "rve"

