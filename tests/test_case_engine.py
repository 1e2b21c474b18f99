# SPDX-License-Identifier: MIT
"""The case engine and the scene registry: every number finite, every name declared once.

The non-finite walk visits every numeric field of every table of every scene generically (the
dataclasses of each scene's ``TABLES``, sub-tables included), so a table added later is covered
without editing this file.
"""

import dataclasses
import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import case_tables, cases, cli, rheology
from fenicsvoid.orientation import closures

REPO = Path(__file__).resolve().parent.parent
NAN, INF = math.nan, math.inf
INFINITE_FIELDS = {("jeffery", "jeffery", "integral_upper"),
                   ("gated_disk", "disk", "integral_upper")}
"""The only keys where inf is a value: the upper limit of the exact Jeffery integrals (spec 05
§4), which the gated disk's tip pressure uses as well."""


def _base(scene):
    """A minimal valid document of a scene (the rve needs a microstructure source)."""
    return {"scene": scene, "generator": {"shape": [8, 8, 8]}} if scene == "rve" else \
        {"scene": scene}


def _bad_values(kind, value):
    """A TOML value of the field's kind carrying one non-finite number ``value``."""
    if kind in (float, int):
        return value
    if kind == "vec3":
        return [0.0, value, 0.0]
    if kind == "vector":
        return [1.0, value]
    if kind in ("mat3", "str_or_mat3"):
        return [[value, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    if kind == "rows3":
        return [[0.0, value, 0.0]]
    if kind == "options":
        return {"some_tolerance": value}
    return None  # str, bool, object: not numeric


def _numeric_fields(cls, prefix=""):
    """(dotted key, kind, infinite) of every numeric field of a table, sub-tables included."""
    out = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        kind = cases.field_kind(cls, f)
        if isinstance(kind, type) and dataclasses.is_dataclass(kind):
            out += _numeric_fields(kind, prefix=f"{prefix}{f.name}.")
        elif _bad_values(kind, 0.0) is not None:
            out.append((f"{prefix}{f.name}", kind, f.metadata.get("infinite", False)))
    return out


def _nest(path, value):
    """{"a": {"b": value}} for the dotted path "a.b"."""
    head, _, rest = path.partition(".")
    return {head: _nest(rest, value) if rest else value}


TABLES = [(scene, table) for scene in cases.SCENES for table in cases.case_module(scene).TABLES]


def test_every_bundled_case_parses():
    files = sorted((REPO / "cases").glob("*.toml"))
    assert len(files) == len(cases.bundled_cases()) > 0
    for path in files:
        case = cases.load_case(path)
        assert case.scene in cases.SCENES, path


@pytest.mark.parametrize(("scene", "table"), TABLES, ids=[f"{s}-{t}" for s, t in TABLES])
def test_non_finite_numbers_are_refused_naming_the_key(scene, table):
    cls = cases.case_module(scene).TABLES[table]
    fields = _numeric_fields(cls)
    assert fields or table == "output", f"[{table}] of {scene} has no numeric field"
    for key, kind, infinite in fields:
        for value in (NAN, INF, -INF):
            data = _base(scene)
            data[table] = {**data.get(table, {}), **_nest(key, _bad_values(kind, value))}
            if infinite and math.isinf(value):
                # accepted by the engine; the table's own range rule may still refuse -inf
                try:
                    cases.parse_case(data)
                except cases.CaseError as err:
                    assert "finite" not in err.expected, (scene, table, key, str(err))
                continue
            with pytest.raises(cases.CaseError) as err:
                cases.parse_case(data)
            assert err.value.key.startswith(f"[{table}] {key}"), (scene, key, str(err.value))
            if kind is int:
                assert err.value.expected == "an integer", str(err.value)
            else:
                assert "finite" in err.value.expected or "not nan" in err.value.expected, \
                    str(err.value)
                assert str(value) in err.value.found, str(err.value)


def test_inf_is_declared_meaningful_only_where_it_is():
    declared = {(scene, table, key) for scene, table in TABLES
                for key, _, infinite in _numeric_fields(cases.case_module(scene).TABLES[table])
                if infinite}
    assert declared == INFINITE_FIELDS
    case = cases.parse_case({"scene": "jeffery", "jeffery": {"integral_upper": INF}})
    assert case.jeffery.integral_upper == INF
    with pytest.raises(cases.CaseError, match=r"\[jeffery\] integral_upper: expected a number "
                       r"\(inf allowed\), not nan, found nan"):
        cases.parse_case({"scene": "jeffery", "jeffery": {"integral_upper": NAN}})
    case = cases.parse_case({"scene": "gated_disk", "disk": {"integral_upper": INF}})
    assert case.disk.integral_upper == INF


@pytest.mark.parametrize("scene", list(cases.SCENES))
def test_unknown_tables_and_keys_are_refused(scene):
    with pytest.raises(cases.CaseError, match="unknown key 'bogus'") as err:
        cases.parse_case({**_base(scene), "bogus": {}})
    assert err.value.key == "bogus"
    for table in cases.case_module(scene).TABLES:
        data = _base(scene)
        data[table] = {**data.get(table, {}), "bogus_key": 1}
        with pytest.raises(cases.CaseError, match="unknown key 'bogus_key'") as err:
            cases.parse_case(data)
        assert err.value.key == f"[{table}] bogus_key"


def test_registry_gives_case_and_scene_modules():
    assert set(cli.SCENE_MODULES) == set(cases.SCENES)
    for scene, package in cases.SCENES.items():
        module = cases.case_module(scene)
        assert module.__name__ == f"{package}.case"
        assert module.TABLES and all(dataclasses.is_dataclass(c) for c in module.TABLES.values())
        assert callable(module.check)
        assert cli.SCENE_MODULES[scene] == f"{package}.scene"
        assert importlib.util.find_spec(cli.SCENE_MODULES[scene]) is not None, scene


@pytest.mark.skip_in_parallel
def test_case_modules_import_no_dolfinx():
    """The engine and every scene's tables load without dolfinx (a fresh interpreter)."""
    names = ", ".join(f"'{p}.case'" for p in cases.SCENES.values())
    code = ("import importlib, sys\nimport fenicsvoid.cases\n"
            f"for m in ({names}):\n    importlib.import_module(m)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('dolfinx', 'ufl', 'basix', 'petsc4py', 'mpi4py', 'dolfinx_mpc')))")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout


@pytest.mark.parametrize(("scene", "table"), [("orientation", "orientation"),
                                              ("rve", "microstructure")])
@pytest.mark.parametrize("name", ["HYBRID", "hybrid", " Hybrid "])
def test_hybrid_is_refused_as_ambiguous_with_both_names(scene, table, name):
    data = _base(scene)
    data[table] = {"closure": name}
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case(data)
    assert err.value.key == f"[{table}] closure"
    assert "'HYBRID' is ambiguous" in err.value.found
    assert "HYB1 is f = (3/2) a:a − 1/2" in err.value.found
    assert "HYB2 is Advani–Tucker's hybrid f = 1 − 27 det a" in err.value.found
    with pytest.raises(ValueError, match="ambiguous: HYB2 .* HYB1"):
        closures.closure(name)


def test_every_closure_name_is_checked_at_load():
    with pytest.raises(cases.CaseError, match=r"\[microstructure\] closure: .*unknown closure "
                       "'ORL'"):
        cases.parse_case({**_base("rve"), "microstructure": {"closure": "ORL"}})
    with pytest.raises(cases.CaseError, match=r"\[orientation\] closure: .*only for dim = 3"):
        cases.parse_case({"scene": "orientation",
                          "orientation": {"closure": "IBOF", "dimension": 2}})
    for name in (*closures.CLOSURES, *closures.ALIASES):
        case = cases.parse_case({**_base("rve"), "microstructure": {"closure": name}})
        assert closures.closure(case.microstructure.closure).name in closures.CLOSURES
    assert not set(closures.ALIASES) & set(closures.AMBIGUOUS)


@pytest.mark.parametrize("name", list(rheology.LAWS))
def test_each_law_builds_from_its_defaults(name):
    law = rheology.LAWS[name]
    model = law.build()
    assert type(model) is law.cls and model.is_newtonian  # every default has n = 1
    # at n = 1 every law is a constant: μ0 = 1 Pa s, Cross μ0 α_T/2 = 0.5 Pa s (exact)
    expected = 0.5 if name == "cross" else 1.0
    assert float(model.viscosity(3.0)) == expected
    case = cases.parse_case({"scene": "fibre", "fluid": {"model": name}})
    assert case.fluid.law(2.0) == law.build(shear_rate=2.0)
    for key in law.keys:
        assert case.fluid.value(key.name) == key.default


def test_fluid_table_keys_come_from_the_registry():
    union = {k.name for law in rheology.LAWS.values() for k in law.keys}
    assert set(case_tables.FibreFluidTable.law_keys()) == union
    for name, law in rheology.LAWS.items():
        for key in sorted(union - set(law.key_names)):
            with pytest.raises(cases.CaseError, match=f"no '{key}' for model '{name}'"):
                cases.parse_case({"scene": "fibre", "fluid": {"model": name, key: 0.5}})
    with pytest.raises(cases.CaseError, match=r"\[fluid\] regularisation: .*positive rate"):
        cases.parse_case({"scene": "fibre", "fluid": {"model": "power_law", "power_index": 0.5,
                                                      "regularisation": 0.0}})


def test_a_law_that_does_not_declare_newtonian_is_not_taken_as_newtonian():
    @dataclasses.dataclass(frozen=True)
    class Undeclared(rheology.ViscosityModel):
        def of_rate_squared(self, s):
            return 1.0 + s

    with pytest.raises(NotImplementedError, match="Undeclared does not declare is_newtonian"):
        Undeclared().newtonian  # noqa: B018


@pytest.mark.parametrize("scene", ["fibre", "deposition", "multiscale"])
@pytest.mark.parametrize("name", [n for n, law in rheology.LAWS.items() if law.has_power_index])
def test_shear_thickening_is_refused(scene, name):
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case({"scene": scene, "fluid": {"model": name, "power_index": 1.5}})
    assert err.value.key == "[fluid] power_index" and err.value.found == 1.5
    assert err.value.expected.startswith("0 < n ≤ 1 (shear-thinning; n > 1 (shear-thickening) "
                                         "is not supported")
    if scene != "multiscale":  # the multiscale chain is Newtonian (its own rule)
        melt = {key: 1.0 for key, _ in case_tables.MELT_LAW_KEYS[name]} if \
            scene == "deposition" else {}   # the deposition scene requires the law's keys
        case = cases.parse_case({"scene": scene, "fluid": {**melt, "model": name,
                                                           "power_index": 1.0}})
        assert case.fluid.law(1.0).is_newtonian


@pytest.mark.parametrize(("solver", "key"), [({"strain": 0.0}, "strain"),
                                             ({"delta_T": 0}, "delta_T")])
def test_rve_load_is_non_zero(solver, key):
    with pytest.raises(cases.CaseError, match="non-zero finite") as err:
        cases.parse_case({**_base("rve"), "solver": solver})
    assert err.value.key == f"[solver] {key}"


def test_rve_density_is_non_negative():
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case({**_base("rve"), "materials": {"void": {"density": -1.0}}})
    assert err.value.key == "[materials] void.density"


def _file(tmp_path, name, content):
    path = tmp_path / f"rank{MPI.COMM_WORLD.rank}_{name}"
    path.write_bytes(content)
    return path


def test_non_utf8_case_file_is_a_case_error(tmp_path):
    text = 'scene = "jeffery"\ntitle = "caf\xe9"\n'
    path = _file(tmp_path, "latin1.toml", text.encode("latin-1"))
    with pytest.raises(cases.CaseError) as err:
        cases.load_case(path)
    offset = len(b'scene = "jeffery"\ntitle = "caf')
    assert (err.value.file, err.value.key, err.value.expected) == (str(path), "encoding",
                                                                   "UTF-8 text")
    assert f"0xe9 that is not UTF-8 at byte offset {offset}" in err.value.found
    bom = _file(tmp_path, "bom.toml", b'\xef\xbb\xbfscene = "jeffery"\ntitle = "t"\n')
    assert cases.load_case(bom).title == "t"


def test_directory_and_non_table_are_case_errors(tmp_path):
    folder = tmp_path / f"rank{MPI.COMM_WORLD.rank}.toml"
    folder.mkdir()
    with pytest.raises(cases.CaseError) as err:
        cases.load_case(folder)
    assert err.value.key == "file" and err.value.expected == "a readable TOML case file"
    path = _file(tmp_path, "flow3.toml", b'scene = "jeffery"\nflow = 3\n')
    with pytest.raises(cases.CaseError, match=r"\[flow\]: expected a table, found 3 \(integer\)"):
        cases.load_case(path)
    with pytest.raises(cases.CaseError, match=r"\[materials\] matrix: expected a table"):
        cases.parse_case({"scene": "rve", "materials": {"matrix": [1.0]}})


def test_integers_beyond_their_range_are_refused():
    with pytest.raises(cases.CaseError, match=r"\[particle\] aspect_ratio: expected a finite "
                       "number, found 1000"):
        cases.parse_case({"scene": "jeffery", "particle": {"aspect_ratio": 10 ** 400}})
    with pytest.raises(cases.CaseError, match=r"\[generator\] seed: expected a 64-bit integer"):
        cases.parse_case({**_base("rve"), "generator": {"shape": [8, 8, 8], "seed": 2 ** 64}})


@pytest.mark.parametrize("value", [1e300, -1e101, 5e-324, 1e-101])
def test_magnitudes_beyond_a_double_products_range_are_refused(value):
    """|x| outside [1e-100, 1e100] (x ≠ 0) is refused by the engine (cases.MAGNITUDE_RANGE):
    a shear rate of 1e300 overflowed in b² of the orbit summary and a print speed of 5e-324
    divided the mass balance to an infinite bead height."""
    data = {"scene": "jeffery", "flow": {"shear_rate": value}}
    with pytest.raises(cases.CaseError, match=r"\[flow\] shear_rate: expected a number of "
                       r"magnitude in \[1e-100, 1e\+100\]"):
        cases.parse_case(data)


@pytest.mark.parametrize("value", [1e100, 1e-100, 0.0])
def test_magnitudes_at_the_range_bounds_pass_the_engine(value):
    assert cases.MAGNITUDE_RANGE == (1e-100, 1e100)
    data = {"scene": "jeffery", "fluid": {"reference_pressure": value}}
    assert cases.parse_case(data).fluid.reference_pressure == value
