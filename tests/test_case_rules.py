# SPDX-License-Identifier: MIT
"""Case rules: ``fenicsvoid check`` refuses what ``run`` would, naming the key and the number.

Each rule is tested on ``parse_case`` alone (no run): the exact key of the :class:`CaseError`,
the number in its message, budgets that pass at their limit and fail one step (or voxel) beyond
it, and agreement with the scene's own validator or step count where the rule mirrors one.
Volume files are written in a temporary folder (a few kB).
"""

import inspect
import math
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import case_tables, cases, kinematics, rheology
from fenicsvoid.coupling import case as multiscale_case
from fenicsvoid.deposition import case as deposition_case
from fenicsvoid.fibre import case as fibre_case
from fenicsvoid.homogenization import case as rve_case
from fenicsvoid.jeffery import case as jeffery_case
from fenicsvoid.microct import case as microct_case
from fenicsvoid.orientation import case as orientation_case

REPO = Path(__file__).resolve().parent.parent
NEWTONIAN_MELT = {"model": "newtonian", "viscosity": 817.0}


def _refused(data, key, path="case.toml"):
    """The CaseError of a document; its key must be exactly ``key``."""
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case(data, path)
    assert err.value.key == key, str(err.value)
    return err.value


def _shared_tmp(tmp_path):
    """One temporary folder for all ranks (rank 0's)."""
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _write(tmp, files):
    """Write {name: bytes or array} on rank 0 (arrays as .npy), then synchronise."""
    if MPI.COMM_WORLD.rank == 0:
        for name, content in files.items():
            if isinstance(content, bytes):
                (tmp / name).write_bytes(content)
            else:
                np.save(tmp / name, content)
    MPI.COMM_WORLD.Barrier()


def _memory():
    total = case_tables.physical_memory()
    assert total is not None and total > 0
    return total


# ----------------------------------------------------------------------- every bundled case


@pytest.mark.parametrize("path", sorted((REPO / "cases").glob("*.toml")), ids=lambda p: p.name)
def test_every_bundled_case_passes_check(path):
    case = cases.load_case(path)
    assert case.scene in cases.SCENES and case.title


def test_physical_memory_is_the_kernel_total():
    meminfo = Path("/proc/meminfo").read_text()      # Linux, the platform of DESIGN.md
    line = next(x for x in meminfo.splitlines() if x.startswith("MemTotal:"))
    kib = int(line.split()[1])
    # both are sysinfo's totalram: equal to within the page rounding of /proc (1 kB units)
    assert abs(_memory() - 1024 * kib) < 4096


# ----------------------------------------------------------------------- 1. micro-CT files


def _volume_case(tmp, volume, segmentation=None):
    data = {"scene": "microct", "volume": volume}
    if segmentation:
        data["segmentation"] = segmentation
    return cases.parse_case(data, tmp / "case.toml")


def test_microct_raw_file_of_the_wrong_size_is_refused_with_both_sizes(tmp_path):
    tmp = _shared_tmp(tmp_path)
    _write(tmp, {"grey.raw": bytes(100), "good.raw": bytes(120)})
    with pytest.raises(cases.CaseError) as err:
        _volume_case(tmp, {"path": "grey.raw", "shape": [4, 5, 6], "dtype": "uint8"})
    assert err.value.key == "[volume] shape"
    assert "holds 100 bytes, but shape (4, 5, 6) of uint8 (1 B)" in err.value.found
    assert "needs 120 bytes (20 missing)" in err.value.found
    # the right size passes the probe, then the scan finds a constant (all-zero) volume
    with pytest.raises(cases.CaseError) as err:
        _volume_case(tmp, {"path": "good.raw", "shape": [4, 5, 6], "dtype": "uint8"})
    assert err.value.key == "[volume] content" and "the one value 0" in err.value.found


@pytest.mark.parametrize(("name", "array", "volume", "key", "found"), [
    ("nan.npy", "nan", {}, "[volume] content", "1 NaN and 0 infinite voxels"),
    ("labels.npy", "label3", {"content": "labels"}, "[volume] content",
     "the value 3 at [p, m, n] = [1, 2, 3]"),
    ("grey.npy", "grey", {"roi_size": 8}, "[volume] roi_size", "ends at 8 > 6 along axis 0"),
    ("grey.npy", "grey", {"roi_size": 4, "roi_corners": [[0, 0, 3]]}, "[volume] roi_corners",
     "ends at 7 > 6 along axis 2"),
    ("grey.npy", "grey", {"shape": [6, 6, 7]}, "[volume] shape", "has shape (6, 6, 6)"),
    ("grey.npy", "grey", {"offset": 16}, "[volume] offset", "16"),
    ("two.npy", "two", {}, "[volume] content", "only the values 0 and 200"),
    ("missing.npy", None, {}, "[volume] path", "does not exist"),
])
def test_microct_volume_file_rules_name_the_volume_key(tmp_path, name, array, volume, key,
                                                       found):
    tmp = _shared_tmp(tmp_path)
    rng = np.random.default_rng(0)
    grey = rng.integers(0, 255, (6, 6, 6)).astype(np.uint8)
    arrays = {"grey": grey, "nan": np.where(np.arange(216).reshape(6, 6, 6) == 17, np.nan,
                                            grey.astype(np.float32)),
              "label3": np.where(np.arange(216).reshape(6, 6, 6) == 51, 3, grey % 3),
              "two": np.where(grey > 127, 200, 0).astype(np.uint8)}
    if array is not None:
        _write(tmp, {name: arrays[array]})
    method = {"segmentation": {"method": "kmeans"}} if array == "two" else {}
    with pytest.raises(cases.CaseError) as err:
        _volume_case(tmp, {"path": name, **volume}, **method)
    assert err.value.key == key, str(err.value)
    assert found in err.value.found, str(err.value)
    assert err.value.file == str(tmp / "case.toml")


def test_microct_readable_volume_passes_and_the_scan_agrees_with_the_data(tmp_path):
    tmp = _shared_tmp(tmp_path)
    grey = np.arange(6 * 7 * 8, dtype=np.uint16).reshape(6, 7, 8)
    _write(tmp, {"grey.npy": grey})
    case = _volume_case(tmp, {"path": "grey.npy", "roi_size": 3, "roi_corners": [[3, 4, 5]]},
                        {"method": "kmeans", "bins": 16})
    stats = microct_case.check_volume(case)
    assert (stats.minimum, stats.maximum) == (0, grey.max())
    roi = grey[3:, 4:, 5:]
    assert stats.rois == (("I", int(roi.min()), int(roi.max())),)


@pytest.mark.parametrize(("synthetic", "volume", "segmentation", "key", "found"), [
    ({"size": 32}, {"roi_size": 40}, {}, "[volume] roi_size", "size = 32 voxels a side"),
    ({"size": 32, "fibre_fraction": 0.0}, {}, {}, "[synthetic] void_shares",
     "void_shares = [0.9, 0.07, 0.03] with fibre_fraction = 0"),
    ({"size": 32, "void_fraction": 0.0, "noise": 0.0}, {}, {"method": "kmeans"},
     "[segmentation] method", "'kmeans' on 2 grey levels"),
])
def test_microct_synthetic_rules(synthetic, volume, segmentation, key, found):
    err = _refused({"scene": "microct", "synthetic": synthetic, "volume": volume,
                    "segmentation": segmentation}, key)
    assert found in err.found, str(err)


def test_microct_synthetic_size_budget_passes_at_the_limit():
    per = microct_case.SYNTHETIC_BYTES_PER_VOXEL
    n = int(round((_memory() / per) ** (1 / 3)))
    while n ** 3 * per > _memory():
        n -= 1
    while (n + 1) ** 3 * per <= _memory():
        n += 1
    cases.parse_case({"scene": "microct", "synthetic": {"size": n}})
    err = _refused({"scene": "microct", "synthetic": {"size": n + 1}}, "[synthetic] size")
    assert f"size = {n + 1}: {case_tables.count_text((n + 1) ** 3)} voxels × {per} B" in err.found


# ----------------------------------------------------------------------- 2. budgets


def test_jeffery_tiny_step_is_refused_with_the_step_count_and_the_history():
    err = _refused({"scene": "jeffery", "time": {"t_end": 20.0, "dt": 1e-12}}, "[time] dt")
    steps = math.ceil(20.0 / 1e-12 - 1e-9)
    assert err.found.startswith("dt = 1e-12 s gives 2.00e+13 steps over t_end = 20 s (≈ ")
    assert case_tables.bytes_text(steps * jeffery_case.BYTES_PER_STEP) in err.found
    assert err.expected.startswith(f"at most {jeffery_case.MAX_STEPS} steps")


def test_jeffery_automatic_end_time_counts_one_period():
    # simple shear, r_e = 6: one period 2π(r_e + 1/r_e)/γ̇ = 38.746 s (spec 05 (5.68))
    period = 2 * math.pi * (6 + 1 / 6)
    err = _refused({"scene": "jeffery", "time": {"dt": 1e-9}}, "[time] dt")
    steps = math.ceil(period / 1e-9 - 1e-9)
    assert f"gives {case_tables.count_text(steps)} steps over the automatic t_end = " \
           f"{period:.6g} s (regime 'tumbling')" in err.found
    # the default step 0.01/γ̇ with a long t_end: the key is t_end
    err = _refused({"scene": "jeffery", "time": {"t_end": 1e5}}, "[time] t_end")
    assert "the default dt = 0.01/max(γ̇_c, ω_c) = 0.01 s gives 10000000 steps" in err.found


def test_jeffery_budget_passes_at_the_limit():
    scene_steps = jeffery_case.MAX_STEPS
    cases.parse_case({"scene": "jeffery", "time": {"t_end": 1.0, "n_steps": scene_steps}})
    err = _refused({"scene": "jeffery", "time": {"t_end": 1.0, "n_steps": scene_steps + 1}},
                   "[time] n_steps")
    assert f"n_steps = {scene_steps + 1} over t_end = 1 s" in err.found
    rk4 = {"method": "rk4"}   # no quadrature: the steps alone count
    cases.parse_case({"scene": "jeffery", "jeffery": rk4,
                      "time": {"t_end": 0.5 * scene_steps, "dt": 0.5}})
    _refused({"scene": "jeffery", "jeffery": rk4,
              "time": {"t_end": 0.5 * scene_steps + 0.25, "dt": 0.5}}, "[time] dt")


def test_jeffery_plan_matches_the_scene_orbit():
    from fenicsvoid.jeffery import orbits

    for data in ({"scene": "jeffery"}, {"scene": "jeffery", "flow": {"type": "SUA"}},
                 {"scene": "jeffery", "time": {"t_end": 3.0, "dt": 0.07}}):
        case = cases.parse_case(data)
        t_end, steps, units, _ = jeffery_case.plan(case)
        # closed form (SS, SUA): each step cut into sub-intervals of ≤ 0.05 strain units
        # (rate 1 1/s for SS: dt = 0.07 s gives 2 per step)
        assert units == steps * (2 if data.get("time") else 1), data
        tm = case.time
        orb = orbits.orbit(case.flow.velocity_gradient, case.particle.aspect_ratio,
                           case.particle.angles, tm.t_end or None,
                           **({"dt": tm.dt} if tm.dt else {}))
        assert (t_end, steps) == (orb.t[-1], len(orb.t) - 1), data


def test_jeffery_closed_form_quadrature_budget_passes_at_the_limit():
    # simple shear at 1/s: max(γ̇_c, ω_c) = 1 1/s, one sub-interval per 0.05 strain units
    limit = jeffery_case.MAX_STEPS * jeffery_case.QUADRATURE_STRAIN      # 5e4 s
    cases.parse_case({"scene": "jeffery", "time": {"t_end": limit, "n_steps": 10}})
    err = _refused({"scene": "jeffery", "time": {"t_end": limit + 0.05, "n_steps": 10}},
                   "[time] t_end")
    # ten steps of 5000.005 s, each cut into ceil(5000.005/0.05) = 100001 sub-intervals
    assert err.found.startswith("n_steps = 10 over t_end = 50000.1 s; at max(γ̇_c, ω_c) = 1 "
                                "1/s that is 5e+04 units of strain, and the closed form's ψ "
                                "quadrature takes about 1000010 sub-intervals of at most 0.05")
    # RK4 has no quadrature: the same run length in 10 steps passes
    cases.parse_case({"scene": "jeffery", "jeffery": {"method": "rk4"},
                      "time": {"t_end": 2 * limit, "n_steps": 10}})


@pytest.mark.parametrize("scene", ["jeffery", "fibre"])
def test_numbers_the_orbit_cannot_evaluate_name_the_extreme_input(scene, monkeypatch):
    from fenicsvoid.jeffery import orbits

    def overflow(*args, **kwargs):
        raise OverflowError(34, "Numerical result out of range")

    monkeypatch.setattr(orbits, "orbit", overflow)
    err = _refused({"scene": scene, "flow": {"type": "SUA", "shear_to_extension": 1e-40}},
                   "[flow] shear_to_extension")
    assert err.found.startswith("aspect_ratio = 6, shear_rate = 1, shear_to_extension = 1e-40, "
                                "stall_tolerance = 0.0001 (OverflowError: ")
    err = _refused({"scene": scene, "particle": {"aspect_ratio": 1e60}},
                   "[particle] aspect_ratio")


def test_jeffery_closed_form_for_a_coupled_flow_is_refused():
    L = [[0.1, 0.0, 0.2], [0.0, -0.3, 0.0], [0.0, 1.0, 0.2]]
    err = _refused({"scene": "jeffery", "flow": {"type": "custom", "L": L},
                    "jeffery": {"method": "closed"}}, "[jeffery] method")
    assert "method = 'closed' with L = [[0.1, 0.0, 0.2]" in err.found


def test_fibre_step_budget_with_the_number():
    err = _refused({"scene": "fibre", "time": {"t_end": 20.0, "dt": 1e-9}}, "[time] dt")
    assert err.found == "dt = 1e-09 s gives 2.00e+10 steps over t_end = 20 s"
    assert err.expected.startswith(f"at most {fibre_case.MAX_STEPS} steps for a Newtonian")
    cases.parse_case({"scene": "fibre", "time": {"t_end": 1.0,
                                                 "n_steps": fibre_case.MAX_STEPS}})
    _refused({"scene": "fibre", "time": {"t_end": 1.0, "n_steps": fibre_case.MAX_STEPS + 1}},
             "[time] n_steps")
    gnf = {"model": "power_law", "power_index": 0.5}
    limit = fibre_case.MAX_STEPS_SHEAR_THINNING
    cases.parse_case({"scene": "fibre", "fluid": gnf, "time": {"t_end": 1.0, "n_steps": limit}})
    err = _refused({"scene": "fibre", "fluid": gnf,
                    "time": {"t_end": 1.0, "n_steps": limit + 1}}, "[time] n_steps")
    assert "shear-thinning" in err.expected


def test_fibre_automatic_horizon_counts_three_shear_periods():
    # SS tumbles with the shear period itself: the horizon is 3·2π(r_e + 1/r_e)/γ̇
    horizon = 3 * 2 * math.pi * (6 + 1 / 6)
    err = _refused({"scene": "fibre", "time": {"dt": 1e-6}}, "[time] dt")
    steps = math.ceil(horizon / 1e-6 - 1e-9)
    assert f"gives {case_tables.count_text(steps)} steps over the automatic t_end = " \
           f"{horizon:.6g} s" in err.found


@pytest.mark.parametrize("data", [
    {"particle": {"shape": "ellipse"}},
    {"particle": {"shape": "ellipse"}, "time": {"t_end": 2.0, "dt": 0.013}},
    {"flow": {"type": "SUA", "shear_to_extension": 4.0}},
    {"flow": {"type": "PST"}, "particle": {"direction": [0.3, 1.0, 0.2]}},
])
def test_fibre_planned_steps_match_the_scene(data):
    from fenicsvoid.fibre import scene

    case = cases.parse_case({"scene": "fibre", **data})
    s = scene.setup(case)
    tm = case.time
    t_end_hat = tm.t_end * s.rate if tm.t_end else 3 * scene._horizon(
        s, scene._jeffery_reference(s))
    dt_hat = tm.dt * s.rate if tm.dt else 0.1
    assert fibre_case.planned_steps(case)[0] == max(1, math.ceil(t_end_hat / dt_hat - 1e-9))


def test_orientation_transient_budget_passes_at_the_limit():
    limit = orientation_case.MAX_TRANSIENT_STEPS
    transient = {"transient": True, "C_I": 0.01, "aspect_ratio": 6.0}
    cases.parse_case({"scene": "orientation", "orientation": transient,
                      "time": {"t_end": 0.5 * limit, "dt": 0.5}})
    err = _refused({"scene": "orientation", "orientation": transient,
                    "time": {"t_end": 0.5 * limit + 0.5, "dt": 0.5}}, "[time] dt")
    assert err.found.startswith(f"dt = 0.5 s gives {limit + 1} steps over t_end = ")
    err = _refused({"scene": "orientation", "orientation": transient,
                    "time": {"t_end": 300.0, "dt": 1e-9}}, "[time] dt")
    assert "gives 3.00e+11 steps over t_end = 300 s" in err.found
    # the adaptive transient and the steady state alone have no step budget
    cases.parse_case({"scene": "orientation", "orientation": transient,
                      "time": {"t_end": 1e9}})
    cases.parse_case({"scene": "orientation", "time": {"t_end": 1.0, "dt": 1e-12}})


def test_orientation_step_count_matches_the_integrator():
    from fenicsvoid.orientation import transient

    case = cases.parse_case({"scene": "orientation", "orientation": {"transient": True},
                             "time": {"t_end": 1.0, "dt": 0.3}})
    tr = transient.rk4(case.orientation.build_model(), kinematics.velocity_gradient("SS", 1.0),
                       np.eye(3) / 3, case.time.t_end, dt=case.time.dt)
    assert len(tr.t) - 1 == math.ceil(1.0 / 0.3 - 1e-12) == 4


def _multiscale(**multiscale):
    return {"scene": "multiscale", "fluid": NEWTONIAN_MELT, "multiscale": multiscale}


def test_multiscale_history_budget_passes_at_the_limit():
    from fenicsvoid.coupling import streamlines

    default = inspect.signature(streamlines.streamlines).parameters["max_samples"].default
    assert multiscale_case.MAX_SAMPLES == default
    angles = 13
    per_line = ((multiscale_case.MAX_SAMPLES + 1)
                * (multiscale_case.BYTES_PER_SAMPLE
                   + angles * multiscale_case.BYTES_PER_SAMPLE_ANGLE))
    n = _memory() // per_line - 1           # n + 1 streamlines (ψc) fit
    cases.parse_case(_multiscale(n_streamlines=n, initial_angles=angles))
    err = _refused(_multiscale(n_streamlines=n + 1, initial_angles=angles),
                   "[multiscale] n_streamlines")
    assert f"n_streamlines = {n + 1} (+ ψc) × initial_angles = 13" in err.found
    assert case_tables.bytes_text((n + 2) * per_line) in err.found


def test_rve_memory_budget_passes_at_the_limit():
    per = 3 * 64 * 64 * rve_case.BYTES_PER_DOF           # bytes per voxel layer of 64 × 64
    nz = _memory() // per
    cases.parse_case({"scene": "rve", "generator": {"shape": [64, 64, nz]}})
    err = _refused({"scene": "rve", "generator": {"shape": [64, 64, nz + 1]}},
                   "[generator] shape")
    dofs = 3 * 64 * 64 * (nz + 1)
    assert f"[64, 64, {nz + 1}] voxels, degree 1: {case_tables.count_text(dofs)} " \
           "displacement DOFs" in err.found
    # degree 2: eight nodes per voxel
    assert rve_case.fe_memory((4, 5, 6), 2)[0] == 3 * 8 * 120


def test_rve_voxels_file_is_budgeted_on_its_shape(tmp_path, monkeypatch):
    tmp = _shared_tmp(tmp_path)
    _write(tmp, {"rve.npy": np.zeros((4, 5, 6), np.uint8)})
    data = {"scene": "rve", "microstructure": {"voxels": "rve.npy"}}
    cases.parse_case(data, tmp / "rve.toml")
    # a machine of 1 MB: 360 DOFs × 4700 B = 1.69 MB do not fit
    monkeypatch.setattr(case_tables, "physical_memory", lambda: 10 ** 6)
    err = _refused(data, "[microstructure] voxels", tmp / "rve.toml")
    assert err.found.startswith("[4, 5, 6] voxels, degree 1: 360 displacement DOFs × 4700 B")
    assert "977 KiB of physical memory" in err.expected


# ----------------------------------------------------------------------- 3. melt laws


@pytest.mark.parametrize("scene", ["deposition", "multiscale"])
@pytest.mark.parametrize("model", list(rheology.LAWS))
def test_melt_law_parameters_are_required(scene, model):
    required = dict(case_tables.MELT_LAW_KEYS[model])
    full = {"model": model, **{key: 0.5 if key == "power_index" else 817.0 for key in required}}
    cases.parse_case({"scene": scene, "fluid": full})
    for key, what in required.items():
        fluid = {k: v for k, v in full.items() if k != key}
        err = _refused({"scene": scene, "fluid": fluid}, f"[fluid] {key}")
        assert err.found == "nothing (missing key)"
        assert err.expected.startswith(f"{what} for model = '{model}' (the {scene} scene")


def test_melt_law_keys_cover_every_law():
    assert set(case_tables.MELT_LAW_KEYS) == set(rheology.LAWS)
    for name, keys in case_tables.MELT_LAW_KEYS.items():
        assert {k for k, _ in keys} <= set(rheology.LAWS[name].key_names)


def test_jeffery_and_fibre_keep_the_default_viscosity():
    assert cases.parse_case({"scene": "jeffery"}).fluid.viscosity == 1.0
    assert cases.parse_case({"scene": "fibre"}).fluid.value("viscosity") == 1.0


# ----------------------------------------------------------------------- 4. domain factor


@pytest.mark.parametrize("m", [1.5, 2.0, 2.0000001, 4.0, 0.0])
def test_multiscale_domain_factor_agrees_with_the_scene(m):
    from fenicsvoid.coupling import scene

    try:
        scene.MultiscaleOptions(domain_factor=m if m else None)
        accepted = True
    except ValueError:
        accepted = False
    if accepted:
        cases.parse_case(_multiscale(domain_factor=m))
    else:
        err = _refused(_multiscale(domain_factor=m), "[multiscale] domain_factor")
        assert err.found == m and "m > 2" in err.expected


# ----------------------------------------------------------------------- 5. fibre


@pytest.mark.parametrize(("solver", "key", "found"), [
    ({"h_far": 300.0}, "[solver] h_far", "h_far = 300"),            # R = 40·6 = 240 b
    ({"h_outer": 250.0}, "[solver] h_outer", "h_outer = 250"),
    ({"h_tip": 7.0, "h_surface": 7.0, "h_far": 7.0}, "[solver] h_tip", "h_tip = 7"),
    ({"h_far": 0.05}, "[solver] h_far", "h_surface = 0.1 (default), h_far = 0.05"),
    ({"h_tip": 0.2}, "[solver] h_tip", "h_tip = 0.2, h_surface = 0.1 (default)"),
    ({"h_outer": 2.0}, "[solver] h_outer", "h_outer = 2"),
])
def test_fibre_mesh_sizes(solver, key, found):
    err = _refused({"scene": "fibre", "particle": {"shape": "ellipse"}, "solver": solver}, key)
    assert found in err.found, str(err)
    if key == "[solver] h_far" and "300" in found:
        assert "R = domain_factor·r_e = 40·6 = 240" in err.expected


def test_fibre_mesh_sizes_that_pass_are_accepted_by_the_mesher():
    from fenicsvoid.fibre import geometry

    for path in sorted((REPO / "cases").glob("fibre*.toml")):
        case = cases.load_case(path)
        dim = fibre_case.dimension(case)
        geometry.MeshSizes(**{k: fibre_case.solver_option(case, f"h_{k}", dim)
                              for k in ("tip", "surface", "far")},
                           growth=fibre_case.solver_option(case, "growth", dim))


def test_fibre_particle_and_time_rules():
    err = _refused({"scene": "fibre", "particle": {"aspect_ratio": 0.5}},
                   "[particle] aspect_ratio")
    assert err.found == 0.5
    for r_e in (1.0, 1.01, 200.0):      # meshed and run in 2D (module docstring)
        cases.parse_case({"scene": "fibre", "particle": {"shape": "ellipse",
                                                         "aspect_ratio": r_e}})
    _refused({"scene": "fibre", "time": {"t_end": math.nan}}, "[time] t_end")


@pytest.mark.parametrize(("flow", "key", "found"), [
    ({"type": "SUA"}, "[flow] type", "type = 'SUA' with L11 = -1 1/s"),
    ({"type": "BA"}, "[flow] type", "type = 'BA' with L11 = -2 1/s"),
    ({"type": "custom", "L": [[0.0, 0.5, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]}, "[flow] L",
     "custom L with L12 = 0.5 1/s"),
    ({"type": "custom", "L": [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]}, "[flow] L",
     "Gamma = 0"),
])
def test_fibre_2d_flow_must_lie_in_the_plane(flow, key, found):
    err = _refused({"scene": "fibre", "particle": {"shape": "ellipse"}, "flow": flow}, key)
    assert found in err.found, str(err)


def test_fibre_2d_planar_flows_pass():
    for flow in ({"type": "SS"}, {"type": "STA"},
                 {"type": "custom", "L": [[0.0, 0.0, 0.0], [0.0, -0.1, 0.0], [0.0, 1.0, 0.1]]}):
        cases.parse_case({"scene": "fibre", "particle": {"shape": "ellipse"}, "flow": flow})


# ----------------------------------------------------------------------- 6. deposition


def _deposition(**tables):
    return {"scene": "deposition", "fluid": NEWTONIAN_MELT, **tables}


def test_deposition_mesh_sizes_are_refused_as_the_mesher_refuses_them():
    err = _refused(_deposition(solver={"h_bulk": 1e-5}), "[solver] h_bulk")
    assert err.found == ("h_corner = 1.585e-05 m (default), h_surface = 3.9625e-05 m (default), "
                         "h_bulk = 1e-05 m")
    err = _refused(_deposition(solver={"h_corner": 5e-5}), "[solver] h_corner")
    assert "h_corner = 5e-05 m, h_surface = 3.9625e-05 m (default)" in err.found
    with pytest.raises(ValueError, match="corner ≤ surface ≤ bulk"):   # the mesher agrees
        deposition_case.DepositionSolverTable(h_bulk=1e-5).mesh_sizes(3.17e-3)


def test_deposition_mesh_sizes_defaults_and_given_values():
    """Defaults of the table docstring (D/40, D/200, D/80, growth 0.25, contact point at the
    corner size / 3 when not given); given sizes converted from m to mm."""
    case = cases.parse_case(_deposition())
    D = case.geometry.capillary_width / deposition_case.MM
    sizes = case.solver.mesh_sizes(case.geometry.capillary_width)
    assert (sizes.bulk, sizes.corner, sizes.surface, sizes.growth) == \
        pytest.approx((D / 40, D / 200, D / 80, 0.25), rel=1e-15)
    case = cases.parse_case(_deposition(solver={"h_bulk": 2.4e-4, "h_corner": 4.8e-5,
                                                "h_surface": 1.2e-4, "growth": 0.4}))
    sizes = case.solver.mesh_sizes(case.geometry.capillary_width)
    assert (sizes.bulk, sizes.corner, sizes.surface, sizes.growth) == \
        pytest.approx((0.24, 0.048, 0.12, 0.4), rel=1e-12)


def test_fixed_free_surface_needs_the_level_flow():
    err = _refused(_deposition(free_surface={"mode": "fixed"},
                               geometry={"inlet_speed": 0.03}), "[free_surface] mode")
    assert err.found == "'fixed' with h_b = U_in·W_in/V_s = 0.0015 m ≠ gap = 0.0012 m"
    cases.parse_case(_deposition(free_surface={"mode": "fixed"}))    # preset L: h_b = H_g
    cases.parse_case(_deposition(geometry={"inlet_speed": 0.03}))    # FS1 takes any h_b
