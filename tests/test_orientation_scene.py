# SPDX-License-Identifier: MIT
"""The orientation scene end to end: case file → summary.json, CSV, figure, field files."""

import json
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli, output
from fenicsvoid.orientation import closures, models, newton

REPO = Path(__file__).resolve().parent.parent
CONTRACT = ("a_steady", "eigenvalues", "principal_direction", "angle_in_plane",
            "newton_iterations", "residual_norm", "converged")


def _shared_tmp(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _run(tmp_path, data, name="case"):
    case = cases.parse_case(data, str(_shared_tmp(tmp_path) / f"{name}.toml"))
    out = _shared_tmp(tmp_path) / name
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    return doc, out


def test_bundled_shear_case_summary(tmp_path):
    case = cases.load_case(REPO / "cases" / "orientation_ft_shear.toml")
    out = _shared_tmp(tmp_path) / "ss"
    cli.run_case(case, out, MPI.COMM_WORLD)
    doc = json.loads((out / "summary.json").read_text())
    for key in CONTRACT:
        assert key in doc and key in doc["units"], key
    assert doc["converged"] is True and doc["newton_iterations"] <= 8
    a = np.array(doc["a_steady"])
    # the library root in the standard frame (v1 = γ̇x2) permuted to the scene's (v3 = γ̇X2)
    model = models.model("FT", closures.closure("IBOF"), C_I=0.01, aspect_ratio=6.0)
    L = np.zeros((3, 3))
    L[0, 1] = 1.0
    ref = newton.steady_state(model, L).a[0]
    perm = [2, 1, 0]  # flow x1 → X3, gradient x2 → X2, vorticity x3 → X1
    np.testing.assert_allclose(a, ref[np.ix_(perm, perm)], atol=1e-10)
    lam = np.array(doc["eigenvalues"])
    assert lam[0] >= lam[1] >= lam[2] and abs(lam.sum() - 1) < 1e-12
    p = np.array(doc["principal_direction"])
    np.testing.assert_allclose(a @ p, lam[0] * p, atol=1e-10)
    # tilted from the flow axis X3 towards the gradient axis X2 (a23 > 0)
    assert 0 < doc["angle_in_plane"] < 0.2 and a[1, 2] > 0
    assert doc["angle_in_plane"] == pytest.approx(np.arctan2(p[1], p[2]), abs=1e-14)
    assert doc["units"]["angle_in_plane"] == "rad"


def test_transient_case_writes_history_and_figure_approaching_newton(tmp_path):
    case = cases.load_case(REPO / "cases" / "orientation_ft_shear_transient.toml")
    out = _shared_tmp(tmp_path) / "tr"
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    assert doc["transient_steady"] is True
    # event at ‖R‖ < 1e-8 γ̇; ‖J⁻¹‖ ≲ 1/(6 C_I γ̇) ≈ 13 s bounds |a(t) − a_NR| by ~1.3e-7
    assert doc["transient_max_difference"] < 2e-7
    cols, units = output.read_csv(out / "history.csv")
    assert {"t", "a11", "a12", "a13", "a22", "a23", "a33", "residual_norm"} <= set(cols)
    assert units["t"] == "s" and units["a11"] == "" and units["residual_norm"] == "1/s"
    assert cols["a11"][0] == pytest.approx(1 / 3)
    assert cols["a33"][-1] == pytest.approx(doc["a_steady"][2][2], abs=2e-7)
    assert (out / "history.png").stat().st_size > 10_000


def test_rk4_transient_and_custom_mixed_flow(tmp_path):
    data = {"scene": "orientation",
            "flow": {"type": "custom",
                     "L": [[0.0, 0.0, 0.0], [0.0, -0.1, 0.0], [0.0, 1.0, 0.1]]},
            "orientation": {"model": "RSC", "closure": "ORF", "C_I": 0.01, "k": 0.1,
                            "initial": [[0.1, 0, 0], [0, 0.35, 0.05], [0, 0.05, 0.55]],
                            "transient": True},
            "time": {"t_end": 20.0, "dt": 0.1}, "output": {"figures": False}}
    doc, out = _run(tmp_path, data)
    assert doc["converged"] and doc["transient_method"] == "RK4"
    assert doc["transient_steps"] == 200 and not (out / "history.png").exists()
    # same root as FT (spec 06 §2.9)
    ft = dict(data, orientation={"model": "FT", "closure": "ORF", "C_I": 0.01})
    doc_ft, _ = _run(tmp_path, ft, "ft")
    np.testing.assert_allclose(doc["a_steady"], doc_ft["a_steady"], atol=1e-8)


def test_field_from_L_file(tmp_path):
    tmp = _shared_tmp(tmp_path)
    rng = np.random.default_rng(0)
    n = 50
    L = np.zeros((n, 3, 3))
    L[:, 2, 1] = 1.0
    L[:, 1, 1] = -rng.uniform(0, 0.2, n)
    L[:, 2, 2] = -L[:, 1, 1]
    if MPI.COMM_WORLD.rank == 0:
        np.save(tmp / "field.npy", L)
    MPI.COMM_WORLD.Barrier()
    data = {"scene": "orientation", "flow": {"L_file": "field.npy"},
            "orientation": {"model": "FT", "closure": "NAT1", "C_I": 0.01}}
    doc, out = _run(tmp_path, data)
    assert doc["converged"] and doc["n_points"] == n and doc["n_converged"] == n
    field = np.load(out / "a_steady.npy")
    assert field.shape == (n, 3, 3)
    np.testing.assert_allclose(field[0], doc["a_steady"], atol=1e-15)
    ref = newton.steady_state(models.model("FT", closures.closure("NAT1"), C_I=0.01),
                              L[7], "isotropic")
    np.testing.assert_allclose(field[7], ref.a[0], atol=1e-10)
    cols, units = output.read_csv(out / "points.csv")
    assert len(cols["point"]) == n and cols["a33"][7] == pytest.approx(field[7, 2, 2])
    assert units["angle_in_plane"] == "rad" and units["growth_rate"] == "1/s"
    assert doc["status_counts"] == {"converged": n}
    assert (out / "points.png").is_file()  # the steady states as a figure

def test_planar_case(tmp_path):
    data = {"scene": "orientation",
            "orientation": {"model": "FT", "closure": "HYB1", "dimension": 2, "C_I": 0.01,
                            "aspect_ratio": 6.0}}
    doc, _ = _run(tmp_path, data)
    a = np.array(doc["a_steady"])
    assert doc["converged"] and np.all(a[0] == 0) and abs(np.trace(a) - 1) < 1e-14
    assert 0 < doc["angle_in_plane"] < 0.3


@pytest.mark.parametrize(("orientation", "key", "word"), [
    ({"model": "FTT"}, "[orientation] model", "did you mean 'FT'"),
    ({"model": "FT", "k": 0.1}, "[orientation] k", "no 'k' for model 'FT'"),
    ({"model": "RSC", "k": 1.5}, "[orientation] k", "k"),
    ({"closure": "IBOF", "dimension": 2}, "[orientation] closure", "3-D"),
    ({"aspect_ratio": 6.0, "shape_factor": 0.9}, "[orientation] shape_factor", "both"),
    ({"initial": "random"}, "[orientation] initial", "random"),
    ({"initial": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "[orientation] initial", "unit trace"),
    ({"colsure": "IBOF"}, "[orientation] colsure", "did you mean 'closure'"),
])
def test_bad_orientation_tables_name_the_key(orientation, key, word):
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case({"scene": "orientation", "orientation": orientation}, "bad.toml")
    assert err.value.key == key
    assert word in str(err.value)


def test_bad_L_file(tmp_path):
    tmp = _shared_tmp(tmp_path)
    if MPI.COMM_WORLD.rank == 0:
        np.save(tmp / "bad.npy", np.zeros((4, 2, 2)))
    MPI.COMM_WORLD.Barrier()
    for flow, word in [({"L_file": "missing.npy"}, "readable"),
                       ({"L_file": "bad.npy"}, "(N, 3, 3)"),
                       ({"L_file": "bad.npy", "type": "SS"}, "not both")]:
        with pytest.raises(cases.CaseError, match="L_file") as err:
            cases.parse_case({"scene": "orientation", "flow": flow}, str(tmp / "c.toml"))
        assert word in str(err.value)


def test_unconverged_single_point_fails_with_the_reason(tmp_path):
    data = {"scene": "orientation", "orientation": {"model": "FT", "closure": "ISO",
                                                     "C_I": 0.01}}
    with pytest.raises(RuntimeError, match="nonphysical"):
        _run(tmp_path, data)
    assert not (_shared_tmp(tmp_path) / "case").exists()
