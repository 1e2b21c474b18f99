# SPDX-License-Identifier: MIT
"""Every CSV a run writes states each column's unit in its header (``name [unit]``), in SI.

The table format of :mod:`fenicsvoid.output` (write, read back, old headers), then the quick
scenes end to end: the header cells of every CSV in a results folder, and checks that the
stated units are the physical ones (a rate is the derivative of its angle over the time column,
a pressure over its ``pbar`` is μ γ̇_c in Pa, the deposition's heights are in m).
"""

import copy
import json
import math
import re
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli, output

HEADER_CELL = re.compile(r"^[A-Za-z0-9_]+ \[[^\]]+\]$")
ROUNDING = 1e-11
"""Relative rounding of a value written with 12 significant digits (5e-13), with margin."""


def _shared_dir(tmp_path_factory, name):
    """One folder for all ranks (rank 0 creates it)."""
    path = tmp_path_factory.mktemp(name) if MPI.COMM_WORLD.rank == 0 else None
    return Path(MPI.COMM_WORLD.bcast(str(path) if path else None, root=0))


def _header(path):
    with open(path, encoding="utf-8") as f:
        return f.readline().rstrip("\r\n").split(",")


def _assert_headers_state_units(folder):
    """Every header cell of every CSV under ``folder`` is ``name [unit]``; returns the files."""
    found = sorted(Path(folder).rglob("*.csv"))
    for path in found:
        cells = _header(path)
        bad = [c for c in cells if not HEADER_CELL.match(c)]
        assert not bad, f"{path.name}: header cells without a unit: {bad}"
    return [p.name for p in found]


# --- the table format ---------------------------------------------------------------------


def test_write_read_round_trip_with_units(tmp_path):
    cols = {"t": np.array([0.0, 0.5, 1.0]), "p": np.array([1.5, -2.0e5, 1.0 / 3.0]),
            "converged": np.array([True, False, True]),
            "ratio": np.array([math.nan, math.inf, -0.25])}
    units = {"t": "s", "p": "Pa", "converged": "", "ratio": "", "unused": "m"}
    with output.ResultsFolder(tmp_path / "out") as folder:
        folder.write_csv("table.csv", cols, units)
    path = tmp_path / "out" / "table.csv"
    assert _header(path) == ["t [s]", "p [Pa]", "converged [-]", "ratio [-]"]
    got, got_units = output.read_csv(path)
    assert list(got) == ["t", "p", "converged", "ratio"]
    assert got_units == {"t": "s", "p": "Pa", "converged": "", "ratio": ""}
    for name, values in cols.items():
        # 12 significant digits on disk; nan and inf survive as such
        np.testing.assert_allclose(got[name], np.asarray(values, float), rtol=ROUNDING)


def test_empty_table_and_non_ascii_unit(tmp_path):
    with output.ResultsFolder(tmp_path / "out") as folder:
        folder.write_csv("empty.csv", {"mu": [], "n": []}, {"mu": "Pa·s", "n": "-"})
    got, units = output.read_csv(tmp_path / "out" / "empty.csv")
    assert units == {"mu": "Pa·s", "n": ""} and got["mu"].shape == (0,)


def test_missing_unit_is_a_programming_error(tmp_path):
    with output.ResultsFolder(tmp_path / "out") as folder:
        with pytest.raises(ValueError, match=r"table.csv: columns without a unit: "
                                             r"\['p', 'q'\]"):
            folder.write_csv("table.csv", {"t": [0.0], "p": [1.0], "q": [2.0]}, {"t": "s"})
        with pytest.raises(ValueError, match=r"units must be strings without brackets"):
            folder.write_csv("table.csv", {"t": [0.0]}, {"t": "[s]"})
        with pytest.raises(ValueError, match=r"column names must be letters"):
            folder.write_csv("table.csv", {"t [s]": [0.0]}, {"t [s]": "s"})
        assert not folder.file("table.csv").exists()


def test_read_an_old_header_without_units(tmp_path):
    path = tmp_path / "history.csv"
    path.write_text("t,phi\n0,0\n0.5,0.25\n", encoding="utf-8")
    got, units = output.read_csv(path)
    assert units is None
    np.testing.assert_array_equal(got["t"], [0.0, 0.5])
    np.testing.assert_array_equal(got["phi"], [0.0, 0.25])
    path.write_text("t [s],phi\n0,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"without a unit beside cells with one: \['phi'\]"):
        output.read_csv(path)


def test_npz_round_trip(tmp_path):
    cols = {"x": np.linspace(0.0, 1e-3, 7), "id": np.arange(7)}
    with output.ResultsFolder(tmp_path / "out") as folder:
        folder.write_npz("table.npz", cols, {"x": "m", "id": ""})
        with pytest.raises(ValueError, match=r"columns without a unit: \['id'\]"):
            folder.write_npz("other.npz", cols, {"x": "m"})
    got, units = output.read_npz(tmp_path / "out" / "table.npz")
    assert units == {"x": "m", "id": ""} and list(got) == ["x", "id"]
    np.testing.assert_array_equal(got["x"], cols["x"])      # binary: exact


# --- the quick scenes end to end ----------------------------------------------------------

JEFFERY_RATE, JEFFERY_MU, JEFFERY_P0 = 2.5, 817.0, 1.0e5   # 1/s, Pa s, Pa


def _jeffery_variant():
    """The bundled jeffery_shear case at γ̇ = 2.5 1/s, μ = 817 Pa s, p0 = 1e5 Pa (one period).

    With γ̇ = μ = 1 (the bundled values) s and 1/γ̇, Pa and μγ̇ could not be told apart.
    """
    data = copy.deepcopy(cases.read_document(cases.bundled_folder() / "jeffery_shear.toml"))
    data["flow"]["shear_rate"] = JEFFERY_RATE
    data["fluid"].update(viscosity=JEFFERY_MU, reference_pressure=JEFFERY_P0)
    r_e = data["particle"]["aspect_ratio"]
    data["time"] = {"t_end": 2 * math.pi * (r_e + 1 / r_e) / JEFFERY_RATE, "dt": 0.02}
    data["output"] = {"figures": False}
    return cases.parse_case(data, "jeffery_variant.toml")


@pytest.fixture(scope="module")
def jeffery_runs(tmp_path_factory):
    folder = _shared_dir(tmp_path_factory, "csv_jeffery")
    bundled = cases.load_case(cases.bundled_folder() / "jeffery_shear.toml")
    cli.run_case(bundled, folder / "bundled", MPI.COMM_WORLD)
    doc = cli.run_case(_jeffery_variant(), folder / "variant", MPI.COMM_WORLD)
    return folder, doc


def test_jeffery_headers(jeffery_runs):
    folder, _ = jeffery_runs
    for run in ("bundled", "variant"):
        assert _assert_headers_state_units(folder / run) == ["history.csv"]


def test_jeffery_rates_are_the_derivatives_of_the_angles(jeffery_runs):
    """φ̇, θ̇, ψ̇ (rad/s) are dφ/dt of the φ (rad) and t (s) columns.

    Central differences on the uniform output times: |f'_k − (f_{k+1} − f_{k−1})/(2h)| ≤
    (h²/6) max|f'''|, with f''' estimated from the rate column's second differences (× 2 for
    that estimate), plus the 12-digit rounding of f amplified by 1/h.
    """
    folder, _ = jeffery_runs
    cols, units = output.read_csv(folder / "variant" / "history.csv")
    t = cols["t"]
    h = float(np.diff(t).mean())
    np.testing.assert_allclose(np.diff(t), h, rtol=0, atol=2 * ROUNDING * t.max())
    assert units["t"] == "s"
    for angle in ("phi", "theta", "psi"):
        rate = cols[f"{angle}_rate"]
        assert units[angle] == "rad" and units[f"{angle}_rate"] == f"{units[angle]}/{units['t']}"
        f = cols[angle]
        central = (f[2:] - f[:-2]) / (2 * h)
        third = np.abs(np.diff(rate, 2)).max() / h ** 2
        tol = 2 * h ** 2 / 6 * third + 2 * ROUNDING * max(np.abs(f).max(), 1.0) / h
        np.testing.assert_allclose(rate[1:-1], central, rtol=0, atol=tol)
    # the orbit is the dimensional one: φ̇ of simple shear has the amplitude γ̇ (spec 05 §2.2:
    # φ̇ ranges over [γ̇ r_e²/(r_e² + 1), γ̇/(r_e² + 1)] in magnitude), not 1
    r_e = 6.0
    assert np.abs(cols["phi_rate"]).max() == pytest.approx(JEFFERY_RATE * r_e ** 2
                                                           / (r_e ** 2 + 1), rel=1e-3)


def test_jeffery_pressures_over_pbar_are_mu_gamma_dot(jeffery_runs):
    """(p − p0)/pbar = μ γ̇_c in Pa (5.126): p columns in Pa, pbar columns dimensionless."""
    folder, doc = jeffery_runs
    cols, units = output.read_csv(folder / "variant" / "history.csv")
    assert doc["shear_rate_c"] == pytest.approx(JEFFERY_RATE, rel=1e-14)   # SS: γ̇_c = γ̇
    scale = JEFFERY_MU * doc["shear_rate_c"]                                # Pa
    for key in ("tip", "min", "max"):
        p, pbar = cols[f"p_{key}"], cols[f"pbar_{key}"]
        assert units[f"p_{key}"] == "Pa" and units[f"pbar_{key}"] == ""
        np.testing.assert_allclose(p - JEFFERY_P0, scale * pbar, rtol=0,
                                   atol=2 * ROUNDING * (JEFFERY_P0 + np.abs(p).max()))
    # exact tip value of a spheroid r_e = 6 at φ = π/4: p̄ = −15.5337 (spec 05 §3.3); γ̇ dt =
    # 0.05 as in the scene's test samples φ = π/4 to within Δφ ≈ 0.03: relative error ≤ Δφ²
    assert cols["pbar_tip"].min() == pytest.approx(-15.5337, rel=2e-3)


def _orientation_variant(rate):
    data = copy.deepcopy(cases.read_document(
        cases.bundled_folder() / "orientation_ft_shear_transient.toml"))
    data["flow"]["shear_rate"] = rate
    data["output"] = {"figures": False}
    return cases.parse_case(data, f"orientation_{rate}.toml")


def _field_case(folder, scale):
    """A field of 5 gradients (1/s) scaled by ``scale``, as in the orientation scene's tests."""
    rng = np.random.default_rng(0)
    L = np.zeros((5, 3, 3))
    L[:, 2, 1] = 1.0
    L[:, 1, 1] = -rng.uniform(0, 0.2, 5)
    L[:, 2, 2] = -L[:, 1, 1]
    path = folder / f"field_{scale:g}.npy"
    if MPI.COMM_WORLD.rank == 0:
        np.save(path, scale * L)
    MPI.COMM_WORLD.Barrier()
    data = {"scene": "orientation", "flow": {"L_file": path.name},
            "orientation": {"model": "FT", "closure": "NAT1", "C_I": 0.01}}
    return cases.parse_case(data, folder / f"field_{scale:g}.toml")


@pytest.fixture(scope="module")
def orientation_runs(tmp_path_factory):
    folder = _shared_dir(tmp_path_factory, "csv_orientation")
    comm = MPI.COMM_WORLD
    docs = {"bundled": cli.run_case(cases.load_case(cases.bundled_folder()
                                                    / "orientation_ft_shear_transient.toml"),
                                    folder / "bundled", comm),
            "fast": cli.run_case(_orientation_variant(4.0), folder / "fast", comm)}
    for scale in (1.0, 3.0):
        docs[f"field_{scale:g}"] = cli.run_case(_field_case(folder, scale),
                                                folder / f"field_{scale:g}", comm)
    return folder, docs


def test_orientation_headers(orientation_runs):
    folder, _ = orientation_runs
    assert _assert_headers_state_units(folder / "bundled") == ["history.csv"]
    assert _assert_headers_state_units(folder / "field_1") == ["points.csv"]


def test_orientation_history_is_in_seconds(orientation_runs):
    """Folgar–Tucker is rate-homogeneous: a depends on γ̇t only, so at γ̇ = 4 1/s the history
    in s is that of γ̇ = 1 1/s compressed 4×, and ‖da/dt‖ (1/s) is 4× larger at the same a.

    The run stops at ‖R‖ < 1e-8 γ̇ (the case's steady tolerance): its last time (s) scales as
    1/γ̇ to the event location's accuracy, and its last residual is 1e-8 γ̇ in 1/s.
    """
    folder, docs = orientation_runs
    slow, units = output.read_csv(folder / "bundled" / "history.csv")
    fast, _ = output.read_csv(folder / "fast" / "history.csv")
    assert units["t"] == "s" and units["residual_norm"] == "1/s"
    assert slow["t"][-1] == pytest.approx(docs["bundled"]["transient_t_end"], rel=ROUNDING)
    # the two runs take different adaptive steps: the event times agree to the integrator's
    # tolerance (measured 9e-6)
    assert fast["t"][-1] == pytest.approx(slow["t"][-1] / 4.0, rel=1e-4)
    # the event is located by a root finder on the dense output: ‖R‖ there is the tolerance
    # × γ̇ to that root finder's accuracy (measured 4e-10 relative)
    assert slow["residual_norm"][-1] == pytest.approx(1e-8 * 1.0, rel=1e-6)
    assert fast["residual_norm"][-1] == pytest.approx(1e-8 * 4.0, rel=1e-6)
    for col in ("a11", "a22", "a33"):
        assert units[col] == ""
    trace = slow["a11"] + slow["a22"] + slow["a33"]
    np.testing.assert_allclose(trace, 1.0, atol=1e-8)


def test_orientation_points_rates_scale_with_the_gradient(orientation_runs):
    """points.csv: a_ij do not depend on the magnitude of L; growth rates (1/s) scale with it."""
    folder, _ = orientation_runs
    one, units = output.read_csv(folder / "field_1" / "points.csv")
    three, _ = output.read_csv(folder / "field_3" / "points.csv")
    assert units["growth_rate"] == "1/s" and units["angle_in_plane"] == "rad"
    for col in ("a11", "a22", "a33", "a23", "angle_in_plane"):
        np.testing.assert_allclose(three[col], one[col], rtol=0, atol=1e-9)
    assert np.all(one["growth_rate"] < 0)      # stable steady states
    np.testing.assert_allclose(three["growth_rate"], 3.0 * one["growth_rate"], rtol=1e-6)


# --- deposition: the free-surface history in m -----------------------------------------------

COARSE = {"h_bulk": 2.4e-4, "h_corner": 4.8e-5, "h_surface": 1.2e-4}   # tests/test_deposition


def test_deposition_history_is_si(tmp_path_factory):
    """free_surface_history.csv: end_height and contact_x in m (the solver works in mm).

    The summary's bead_height is the top surface's height at Γ5 on the final shape, the shape
    of the last iteration's flow solve, whose end_height is the history's last row; likewise
    contact_point_x. Both are written with 12 digits.
    """
    data = {"scene": "deposition", "title": "coarse computed",
            "fluid": {"model": "newtonian", "viscosity": 817.0}, "solver": dict(COARSE),
            "free_surface": {"mode": "computed", "relaxation": 0.7},
            "output": {"figures": False, "fields": False}}
    out = _shared_dir(tmp_path_factory, "csv_deposition") / "out"
    cli.run_case(cases.parse_case(data, "<test>"), out, MPI.COMM_WORLD)
    assert _assert_headers_state_units(out) == ["free_surface_history.csv"]
    doc = json.loads((out / "summary.json").read_text())
    cols, units = output.read_csv(out / "free_surface_history.csv")
    assert units["end_height"] == units["contact_x"] == doc["units"]["bead_height"] == "m"
    assert units["max_move"] == units["kinematic_residual"] == units["contact_flux"] == ""
    assert len(cols["iteration"]) == doc["free_surface_iterations"] > 1
    assert cols["end_height"][-1] == pytest.approx(doc["bead_height"], rel=ROUNDING)
    assert cols["contact_x"][-1] == pytest.approx(doc["contact_point_x"], rel=ROUNDING)
    assert cols["kinematic_residual"][-1] == pytest.approx(doc["kinematic_residual"],
                                                           rel=ROUNDING)
    # in m, not mm: the bead is about h_b = 1.2 mm high (the mass balance, 2 %)
    assert cols["end_height"][-1] == pytest.approx(1.2e-3, rel=2e-2)
