"""The RVE's fields for ParaView ([output] fields = true): fields.xdmf against the laminate's
exact solution.

A laminate of isotropic layers normal to x3 under the macroscopic strain ε̂11 = e (every other
component and ΔT zero) has in every layer ε11 = e, ε22 = 0, no shear, and the ε33 that makes
σ33 the same in all layers with ⟨ε33⟩ = 0:

    σ33 = e Σ f_p λ_p/(λ_p + 2μ_p) / Σ f_p/(λ_p + 2μ_p),   ε33_p = (σ33 − λ_p e)/(λ_p + 2μ_p),

so each layer's stress is uniform and its von Mises value exact; Q1 elements represent the
piecewise-linear fluctuation exactly.
"""

import json
from pathlib import Path

from mpi4py import MPI

import h5py
import numpy as np
import pytest

from fenicsvoid import cases, cli
from fenicsvoid.homogenization import generator

COMM = MPI.COMM_WORLD
MATRIX = {"E": 2.55e9, "nu": 0.35, "cte": 90.1e-6, "conductivity": 0.175, "density": 1050.0,
          "specific_heat": 1865.0}
FIBRE = {"E": 230e9, "nu": 0.2, "cte": -0.61e-6, "conductivity": 3.06, "density": 1760.0,
         "specific_heat": 777.0}
LAYERS = [5, 7, 7, 5, 9, 5]  # along x3: matrix, fibre, fibre, matrix, void, matrix
VOXEL = 2e-6


def _table(name, values):
    return f"[{name}]\n" + "".join(f"{k} = {v!r}\n" for k, v in values.items())


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("rve_fields") if COMM.rank == 0 else None
    folder = Path(COMM.bcast(str(path) if path else None, root=0))
    if COMM.rank == 0:
        labels = generator.laminate((3, 3, 6), LAYERS, axis=2).astype(np.int16)
        np.save(folder / "labels.npy", labels)
        (folder / "laminate.toml").write_text(
            'scene = "rve"\ntitle = "laminate fields"\n[microstructure]\nvoxels = "labels.npy"\n'
            f'labels = {{ 5 = "matrix", 7 = "fibre", 9 = "void" }}\nvoxel_size = {VOXEL!r}\n'
            + _table("materials.matrix", MATRIX) + _table("materials.fibre", FIBRE)
            + '[solver]\nmethod = "lu"\n[output]\nfigures = false\nfields = true\n')
    COMM.barrier()
    case = cases.load_case(folder / "laminate.toml")
    doc = cli.run_case(case, folder / "out", COMM)
    return case, doc, folder / "out"


def _lame(E, nu):
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def _read(out):
    with h5py.File(out / "fields.h5", "r") as f:
        x = f["Mesh/mesh/geometry"][...]
        cells = f["Mesh/mesh/topology"][...]
        data = {name: f[f"Function/{name}/0"][...] for name in f["Function"]}
    return x, cells, data


def test_the_fields_are_written_with_their_index(run):
    case, doc, out = run
    assert doc["stage_times"]["fields for ParaView"] >= 0
    index = json.loads((out / "fields.json").read_text())
    assert index["fields"] == {"phase": "", "fluctuation_11": "m", "von_mises_11": "Pa"}
    names = index["phases"]
    x, cells, data = _read(out)
    # lengths in m: the box is 3 × 3 × 6 voxels
    assert x.max(axis=0) == pytest.approx([3 * VOXEL, 3 * VOXEL, 6 * VOXEL], rel=1e-12)
    # the phase of every cell is the label of its layer
    z = x[cells].mean(axis=1)[:, 2]
    layer = np.floor(z / VOXEL).astype(int)
    label_name = {5: "matrix", 7: "fibre", 9: "void"}
    phase = data["phase"][:, 0].astype(int)
    assert [names[str(p)] for p in phase] == [label_name[LAYERS[k]] for k in layer]


def test_the_stress_field_is_the_laminates_exact_solution(run):
    case, doc, out = run
    x, cells, data = _read(out)
    names = json.loads((out / "fields.json").read_text())["phases"]
    e = case.solver.strain
    r = case.solver.void_stiffness_ratio
    props = {"matrix": _lame(MATRIX["E"], MATRIX["nu"]), "fibre": _lame(FIBRE["E"], FIBRE["nu"]),
             "void": _lame(r * MATRIX["E"], MATRIX["nu"])}  # soft void, spec 04 §2.4 option A
    frac = {n: sum(1 for v in LAYERS if {5: "matrix", 7: "fibre", 9: "void"}[v] == n)
            / len(LAYERS) for n in props}
    s33 = e * (sum(frac[n] * lam / (lam + 2 * mu) for n, (lam, mu) in props.items())
               / sum(frac[n] / (lam + 2 * mu) for n, (lam, mu) in props.items()))
    phase = data["phase"][:, 0].astype(int)
    vm = data["von_mises_11"][:, 0]
    for p, name in names.items():
        lam, mu = props[name]
        e33 = (s33 - lam * e) / (lam + 2 * mu)
        s11, s22 = lam * (e + e33) + 2 * mu * e, lam * (e + e33)
        exact = np.sqrt(0.5 * ((s11 - s22) ** 2 + (s22 - s33) ** 2 + (s33 - s11) ** 2))
        cells_p = vm[phase == int(p)]
        assert cells_p.size > 0
        assert np.abs(cells_p - exact).max() <= 1e-7 * max(exact, np.abs(vm).max() * 1e-6), name
    # the fluctuation (m) is periodic: equal on the faces x1 = 0 and x1 = 3 voxels
    u = data["fluctuation_11"]
    lo, hi = np.isclose(x[:, 0], 0.0), np.isclose(x[:, 0], 3 * VOXEL)
    key = lambda pts: np.lexsort((pts[:, 2], pts[:, 1]))  # noqa: E731
    assert np.allclose(u[lo][key(x[lo])], u[hi][key(x[hi])], rtol=0, atol=1e-12 * VOXEL)
    # and it is along x3 only, as the exact solution's
    assert np.abs(u[:, :2]).max() <= 1e-9 * np.abs(u[:, 2]).max()


def test_the_run_has_a_paraview_index_that_opens_its_fields(run, monkeypatch):
    """open_in_paraview.py lists every ParaView file of the folder; run against a stand-in
    for paraview.simple, it opens each one from the script's own folder."""
    import runpy
    import sys
    import types

    _, _, out = run
    if COMM.rank != 0:
        return
    opened = []
    simple = types.ModuleType("paraview.simple")
    simple.OpenDataFile = lambda path: opened.append(path) or path
    for name in ("GetActiveViewOrCreate", "RenameSource", "Render", "ResetCamera", "Show"):
        setattr(simple, name, lambda *a, **k: None)
    monkeypatch.setitem(sys.modules, "paraview", types.ModuleType("paraview"))
    monkeypatch.setitem(sys.modules, "paraview.simple", simple)
    runpy.run_path(str(out / "open_in_paraview.py"))
    assert opened == [str(out / "fields.xdmf")]
