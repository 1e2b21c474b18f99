# SPDX-License-Identifier: MIT
"""p_crit models, the margin to nucleation and the time below p_crit, the risk figures."""

import math
import tempfile
import types
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, output
from fenicsvoid.coupling import figures, frames, nucleation
from fenicsvoid.coupling import pressure_bounds as pb

P_ATM = 101325.0
EXACT = 1e-12
"""Relative tolerance of closed-form answers (a few dozen roundings of O(1) terms)."""


# ------------------------------------------------------------------------- IAPWS-IF97 region 4
@pytest.mark.parametrize(("T", "p_mpa", "half_digit"), [
    (300.0, 3.53658941e-3, 0.5e-11), (500.0, 2.63889776, 0.5e-8), (600.0, 12.3443146, 0.5e-7)])
def test_saturation_pressure_matches_the_if97_verification_values(T, p_mpa, half_digit):
    # IAPWS R7-97(2012) Table 35, printed to 9 digits: within half a unit of the last one
    assert abs(nucleation.saturation_pressure(T) * 1e-6 - p_mpa) <= half_digit


def test_saturation_pressure_at_the_normal_boiling_point():
    # IF97's T_sat(0.101325 MPa) = 373.1243 K; half a unit of its last digit times
    # dp_sat/dT ≈ 3.6 kPa/K is 0.18 Pa
    assert nucleation.saturation_pressure(373.1243) == pytest.approx(P_ATM, abs=0.2)


def test_saturation_pressure_is_monotone_and_vectorised():
    T = np.linspace(*nucleation.IF97_TEMPERATURE_RANGE, 2001)
    p = nucleation.saturation_pressure(T)
    assert p.shape == T.shape and np.all(np.diff(p) > 0)
    # the line ends at the critical pressure p_c = 22.064 MPa of IAPWS R7-97(2012), through
    # which the saturation equation is fitted (1e-9: its coefficients' 14 digits leave ~1e-11)
    assert p[-1] == pytest.approx(22.064e6, rel=1e-9)


@pytest.mark.parametrize("T", [273.0, 650.0, math.nan, math.inf])
def test_saturation_pressure_refuses_temperatures_outside_if97(T):
    with pytest.raises(ValueError, match="melt_temperature: expected a temperature in"):
        nucleation.saturation_pressure(T)


# ------------------------------------------------------------------------- the moisture model
def test_moisture_model_limits():
    # a_w → 0: absolute zero, the 'given' default
    assert nucleation.moisture_critical_pressure(513.15, 0.0) == -P_ATM
    # a_w = 1 at the normal boiling point: the melt boils at atmospheric pressure (gauge 0)
    assert nucleation.moisture_critical_pressure(373.1243, 1.0) == pytest.approx(0.0, abs=0.2)
    # linear in a_w (ideal solution), monotone in T
    p_sat = nucleation.saturation_pressure(513.15)
    for a in (0.01, 0.3, 1.0):
        assert nucleation.moisture_critical_pressure(513.15, a) == pytest.approx(
            a * p_sat - P_ATM, rel=EXACT)
    T = np.linspace(400.0, 600.0, 41)
    pc = [nucleation.moisture_critical_pressure(t, 0.05) for t in T]
    assert np.all(np.diff(pc) > 0)
    # the Laplace term lowers p_crit by exactly 2σ/r (σ = 0.03 N/m, r = 1 µm: 60 kPa)
    p0 = nucleation.moisture_critical_pressure(513.15, 0.05)
    p1 = nucleation.moisture_critical_pressure(513.15, 0.05, surface_tension=0.03,
                                               nucleus_radius=1e-6)
    assert p0 - p1 == pytest.approx(6e4, rel=EXACT)


@pytest.mark.parametrize(("call", "match"), [
    (lambda: nucleation.moisture_partial_pressure(500.0, 1.5), "moisture_activity"),
    (lambda: nucleation.moisture_partial_pressure(500.0, math.nan), "moisture_activity"),
    (lambda: nucleation.laplace_pressure(-0.01, 1e-6), "surface_tension"),
    (lambda: nucleation.laplace_pressure(0.03, 0.0), "nucleus_radius"),
    (lambda: nucleation.critical_pressure(types.SimpleNamespace(
        critical_pressure_model="boil")), "critical_pressure_model")])
def test_model_inputs_are_checked(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ------------------------------------------------------------------------- case keys
def _multiscale(**multiscale):
    return {"scene": "multiscale", "fluid": {"model": "newtonian", "viscosity": 817.0},
            "multiscale": multiscale}


MOIST = {"critical_pressure_model": "moisture", "melt_temperature": 513.15,
         "moisture_activity": 0.05}


def test_case_models_give_p_crit():
    m = cases.parse_case(_multiscale()).multiscale
    assert m.critical_pressure_model == "given" and m.critical_pressure == -P_ATM
    assert nucleation.critical_pressure(m) == -P_ATM
    m = cases.parse_case(_multiscale(critical_pressure=-5e4)).multiscale
    assert nucleation.critical_pressure(m) == -5e4
    m = cases.parse_case(_multiscale(**MOIST)).multiscale
    assert m.critical_pressure is None
    expected = 0.05 * nucleation.saturation_pressure(513.15) - P_ATM
    assert nucleation.critical_pressure(m) == pytest.approx(expected, rel=EXACT)
    values, units = nucleation.critical_pressure_record(m)
    assert set(values) == set(units) and values["critical_pressure"] == nucleation.\
        critical_pressure(m)
    assert values["moisture_partial_pressure"] - values["atmospheric_pressure"] \
        - values["laplace_pressure"] == pytest.approx(values["critical_pressure"], rel=EXACT)
    m = cases.parse_case(_multiscale(**MOIST, surface_tension=0.03,
                                     nucleus_radius=1e-6)).multiscale
    assert nucleation.critical_pressure(m) == pytest.approx(expected - 6e4, rel=EXACT)


@pytest.mark.parametrize(("keys", "key", "found"), [
    ({"critical_pressure_model": "vapour"}, "critical_pressure_model", "'vapour'"),
    ({"melt_temperature": 513.15}, "melt_temperature", "513.15"),
    ({**MOIST, "critical_pressure": 0.0}, "critical_pressure", "0.0"),
    ({**MOIST, "melt_temperature": 700.0}, "melt_temperature", "700.0"),
    ({**MOIST, "melt_temperature": math.nan}, "melt_temperature", "nan"),
    ({**MOIST, "moisture_activity": 1.2}, "moisture_activity", "1.2"),
    ({**MOIST, "moisture_activity": -0.1}, "moisture_activity", "-0.1"),
    ({**MOIST, "moisture_activity": math.nan}, "moisture_activity", "nan"),
    ({"critical_pressure_model": "moisture", "melt_temperature": 513.15},
     "moisture_activity", "nothing (missing key)"),
    ({**MOIST, "surface_tension": 0.03}, "nucleus_radius", "nothing (missing key)"),
    ({**MOIST, "surface_tension": -0.03, "nucleus_radius": 1e-6}, "surface_tension",
     "-0.03"),
    ({**MOIST, "surface_tension": 0.03, "nucleus_radius": 0.0}, "nucleus_radius", "0.0"),
    ({"critical_pressure": math.inf}, "critical_pressure", "inf")])
def test_case_keys_refused(keys, key, found):
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case(_multiscale(**keys), "case.toml")
    assert err.value.key == f"[multiscale] {key}", str(err.value)
    assert found in str(err.value.found)


# ------------------------------------------------------------------------- margin, time below
T_NODES = np.array([0.0, 0.3, 1.1, 2.0, 2.25, 3.7, 5.0])
"""Non-uniform node times with the kink of the V-shaped histories at t = 2 s."""

DEPTH = np.array([1.5e5, 5e4, -1e5, 1e6])
"""p_crit − min p_tip per angle, Pa: below for 3 s, 1 s, never, always."""

SLOPE = 1e5
"""|dp_tip/dt|, Pa/s."""

P_C = -P_ATM


def _history(label="psi1", depth=DEPTH, shift=0.0):
    """p_tip = p_c − d + k|t − 2|: below p_c for |t − 2| < d/k, i.e. 2d/k within [0, 5] s."""
    A, M = len(depth), len(T_NODES)
    p_tip = P_C - depth[:, None] + SLOPE * np.abs(T_NODES - 2.0)[None, :]
    x = np.column_stack([T_NODES * 1e-3 + shift, np.full(M, 1e-3)])
    zeros = np.zeros((A, M))
    return frames.FibreHistory(
        label=label, model="jeffery", theta0=np.linspace(-1.0, 1.0, A), t=T_NODES,
        index=np.arange(M), x=x, p_stream=np.zeros(M), theta=zeros, theta_rate=zeros,
        p_min=p_tip, p_max=p_tip + 1e5, p_tip=p_tip, x_min=np.zeros((A, M, 2)),
        x_max=np.zeros((A, M, 2)), min_at_tip=np.ones((A, M), bool),
        max_at_tip=np.ones((A, M), bool), semi_axes=(42e-6, 7e-6))


def _line(hist, label="psi1"):
    M = len(hist.t)
    return types.SimpleNamespace(
        id=1, label=label, residence_time=float(hist.t[-1]), t=hist.t, x=hist.x,
        p=hist.p_stream, s=hist.t * 1e-3, zone=np.array(["capillary"] * 3 + ["gap"] * (M - 3)),
        zones={"zone1": None, "zone2": {"t": 1.1, "index": 2, "x": hist.x[2]}, "zone3": None})


def test_time_below_is_exact_for_piecewise_linear_histories():
    hist = _history()
    below = pb.time_below(hist.t, pb.margin(hist, P_C))
    np.testing.assert_allclose(below, [3.0, 1.0, 0.0, 5.0], rtol=EXACT, atol=EXACT)
    assert pb.time_below([0.0, 1.0], [[0.0, 0.0]])[0] == 0.0   # on p_crit: not below
    with pytest.raises(ValueError, match="values: expected"):
        pb.time_below(T_NODES, np.zeros((2, 3)))


def test_margin_keys_of_the_streamline_summary():
    hist = _history()
    line = _line(hist)
    corner = hist.x[3]                       # the node of the minima, flagged
    row = pb.streamline_summary(hist, line, critical_pressure=P_C, corners=corner[None],
                                corner_radius=1e-4)
    assert row["margin_min"] == pytest.approx(-1e6, rel=EXACT)     # the always-below angle
    assert row["margin_mean"] == pytest.approx(-np.mean(DEPTH), rel=EXACT)
    assert row["time_below_critical"] == pytest.approx(9.0 / 4.0, rel=EXACT)
    assert row["time_below_critical_max"] == pytest.approx(5.0, rel=EXACT)
    assert row["zone_at_margin_min"] == "gap" and row["x_at_margin_min"] == hist.x[3].tolist()
    assert row["theta0_at_margin_min"] == hist.theta0[3]
    assert row["risk_fraction"] == 0.75
    # without the flagged node at t = 2 s the minimum is at t = 2.25 s: −d + 0.25 k
    assert row["margin_min_outside_corners"] == pytest.approx(-1e6 + 0.25 * SLOPE, rel=EXACT)


def test_margin_map():
    hists = [_history(), _history("psi2", DEPTH[:2], shift=1.0)]
    x, m = pb.margin_map(hists, P_C)
    assert x.shape == (14, 2) and m.shape == (14,)
    v = SLOPE * np.abs(T_NODES - 2.0)
    np.testing.assert_allclose(m, np.concatenate([v - DEPTH.max(), v - DEPTH[:2].max()]),
                               rtol=EXACT)
    _, mean = pb.margin_map(hists, P_C, over="mean")
    np.testing.assert_allclose(mean[:7], v - DEPTH.mean(), rtol=EXACT)
    with pytest.raises(ValueError, match="over: expected one of min, mean"):
        pb.node_margin(hists[0], P_C, over="max")


# ------------------------------------------------------------------------- figures
def _figure_result():
    hists = {lab: _history(lab, shift=k * 1e-3) for k, lab in enumerate(("psi4", "psi_c",
                                                                          "psi19"))}
    lines = [_line(h, lab) for lab, h in hists.items()]
    fig = {"lines": lines, "jeffery": [], "fea": {}, "histories": hists,
           "feature": {"psi4": "psi4", "psi10": "psi_c", "psi18": "psi19"},
           "by_label": {ln.label: ln for ln in lines}, "critical_pressure": P_C,
           "capillary_width": 3.17e-3}
    return output.Result({"corner_points": [[-1.585e-3, 1.2e-3]]}, {}, [], {"figure": fig},
                         None)


def test_figures_have_a_legend_on_every_panel():
    result = _figure_result()
    f = result.data["figure"]
    bounds = figures.pressure_bounds_figure(f)
    assert len(bounds.axes) == 3 and all(ax.get_legend() is not None for ax in bounds.axes)
    # the map reads "histories" (here "jeffery" is empty); its gap comes from Zone 2 (y = 1 mm)
    fig = figures.margin_map_figure(list(f["histories"].values()), P_C,
                                    capillary_width=3.17e-3, gap=figures._gap(f))
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 2 and all(ax.get_legend() is not None for ax in panels)
    assert panels[1].get_ylim() == pytest.approx((0.0, 1.0))
    assert panels[1].get_xlim() == pytest.approx((-1.5 * 3.17, 2.0 * 3.17))


def test_write_figures():
    if MPI.COMM_WORLD.rank != 0:
        return
    with tempfile.TemporaryDirectory() as tmp:
        folder = types.SimpleNamespace(file=lambda name: Path(tmp) / name)
        paths = figures.write_figures(folder, _figure_result())
        names = sorted(p.name for p in Path(tmp).iterdir())
        assert names == ["pressure_bounds.png", "risk_map.png", "streamlines.png"]
        assert sorted(p.name for p in paths) == names
        for p in paths:
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_figure_writes_its_png_when_given_a_path(tmp_path):
    """As the other scenes' figure functions: ``path`` writes the PNG, None writes nothing."""
    f = _figure_result().data["figure"]
    out = tmp_path / f"rank{MPI.COMM_WORLD.rank}"
    out.mkdir()
    figures.streamlines_figure(f["lines"], path=out / "s.png")
    figures.pressure_bounds_figure(f, path=out / "b.png")
    figures.margin_map_figure(list(f["histories"].values()), P_C, capillary_width=3.17e-3,
                              gap=figures._gap(f), path=out / "m.png")
    figures.streamlines_figure(f["lines"])
    assert sorted(p.name for p in out.iterdir()) == ["b.png", "m.png", "s.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in out.iterdir())
