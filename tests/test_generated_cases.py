# SPDX-License-Identifier: MIT
"""Generated inputs over every scene's schema (hypothesis): refused in one line, or run cleanly.

The schema is walked, not written down: the tables of ``cases.case_module(scene).TABLES``, their
dataclass fields and each field's kind (``cases.field_kind``), sub-tables included, so a table
or key added later is covered without editing this file.

* Mutation (per scene, rank 0): one mutation of a bundled case of ``cases/``, on a table and
  key drawn from the file and from the dataclass fields (keys absent from the file included):
  wrong type, wrong shape (an array where a scalar goes, a scalar where an array goes, a wrong
  length or shape, a nested wrong entry), sign flip, zero, huge, tiny, NaN, ±inf, a typo in a
  key or a table name, an unknown key, a table removed or replaced by a scalar, a changed string
  value, the scene or title changed, a non-UTF-8 byte (or another encoding) or a TOML syntax
  error in the text. ``parse_case``/``load_case`` return a ``Case`` or raise ``CaseError``, no
  other exception; its message is one line, names the file and a key (``FILE: KEY: expected X,
  found Y``). A mutation that must be refused (every class but a changed number, a removed
  table, a changed string and a typo that lands on another valid name) must be refused with
  the mutated key. A returned case keeps every number finite (inf only where the field
  declares it, the engine's rule) and its echo in summary.json, read back as a case file, gives
  the same case. The echo is not itself a case file: unset optional keys are ``null``, option
  tables are lists of pairs, inf is the string ``"inf"``; :func:`_from_echo` undoes exactly
  these three, from the schema.
* CLI (every rank, no collective): the mutated case written as TOML; ``check`` exits 2 with
  the one line ``fenicsvoid: error: <the CaseError>`` on rank 0 and nothing on the others (or 0
  for a valid mutation), and so does ``run --out`` for an invalid one, which writes nothing
  beside the case file (no results folder, no scratch folder).
* Valid runs (every rank, collectively): random small cases, valid by construction, of the
  cheap scenes: jeffery and orientation (flow types and custom trace-free L, aspect ratios
  log-uniform over 1e-3..1e3, orientations, short runs; every model and closure of the
  registries at default parameters) and a tiny synthetic micro-CT bead (8–20 voxels a side).
  ``run`` exits 0, with a results folder holding summary.json (every number finite or null, the
  echoed case reading back to the same case) and its marker and nothing left beside it, or 3
  with one line on rank 0. The heavy scenes (fibre, rve, deposition, multiscale) are only
  checked (the two properties above).

MPI: every property draws the same examples on every rank (``derandomize=True``,
``database=None``, no deadline: a timing-dependent outcome would part the ranks). The run
property shares one folder (made on rank 0, broadcast) and decides each example collectively
(the problems of both ranks are gathered and every rank asserts on all of them), so both ranks
take the same path through generation and shrinking: a failure cannot leave a rank waiting in a
collective. The CLI refusal property makes no collective call (an invalid case stops before
any), so each rank uses a folder of its own. The parse property runs on rank 0 only.
``HealthCheck.too_slow`` is suppressed where a rank's timing would otherwise decide whether a
health check fails (an imported scene makes the first example slow on one rank).

Run with ``-s`` to print the tally of outcomes per scene and mutation class (rank 0).
"""

import contextlib
import copy
import dataclasses
import datetime
import functools
import io
import itertools
import json
import math
import tomllib
import traceback
from collections import Counter
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from fenicsvoid import cases, cli, kinematics, output
from fenicsvoid.microct import parameters as microct_parameters
from fenicsvoid.orientation import closures, models

COMM = MPI.COMM_WORLD
REPO = Path(__file__).resolve().parent.parent
BUNDLED = {scene: [] for scene in cases.SCENES}
for _path in sorted((REPO / "cases").glob("*.toml")):
    BUNDLED[tomllib.loads(_path.read_text(encoding="utf-8"))["scene"]].append(_path)
SCENES = list(cases.SCENES)

TALLY = Counter()
"""(property, scene, mutation class, outcome) → examples, printed at the end with ``-s``."""

COMMON = {"derandomize": True, "database": None, "deadline": None}
"""Settings of every property: the same examples on every rank (module docstring)."""

EPS = np.finfo(float).eps


# ----------------------------------------------------------------------------- the schema


def _fields(cls):
    return {f.name: f for f in dataclasses.fields(cls) if f.init}


def _is_table(kind):
    return isinstance(kind, type) and dataclasses.is_dataclass(kind)


def _tables(scene):
    return cases.case_module(scene).TABLES


PLACEHOLDER = {float: 1.0, int: 1, bool: True, str: "x", "vec3": [1.0, 0.0, 0.0],
               "vector": [1.0], "vector_or_empty": [1.0],
               "mat3": [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
               "str_or_mat3": [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
               "rows3": [[0.0, 0.0, 0.0]], "options": {"x_tol": 1.0}}
"""A TOML value of each kind, for a field whose default is None (its numbers get mutated)."""


def _to_toml(value, kind):
    """A Python value of a field (a default) as the TOML value that gives it."""
    if kind == "options":
        return {k: v for k, v in value}
    if _is_table(kind):
        return {name: _to_toml(getattr(value, name), cases.field_kind(kind, f))
                for name, f in _fields(kind).items() if getattr(value, name) is not None}
    if isinstance(value, tuple | list):
        return [_to_toml(v, None) for v in value]
    return value


def _default(cls, f):
    """The TOML value of a field left out of the file (a placeholder where it is None)."""
    kind = cases.field_kind(cls, f)
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:  # a required key
        value = None
    return copy.deepcopy(PLACEHOLDER[kind]) if value is None else _to_toml(value, kind)


@dataclasses.dataclass(frozen=True)
class Target:
    """A key of a scene's schema: ``[table] key`` or ``[table] key.sub`` (a sub-table's key)."""

    table: str
    key: str
    sub: str | None
    cls: type  # the dataclass holding the field (the sub-table's for ``sub``)
    kind: object
    infinite: bool

    @property
    def name(self):
        return f"[{self.table}] {self.key}" + (f".{self.sub}" if self.sub else "")


@functools.cache
def _all_targets(scene):
    """Every key of a scene's schema, sub-table keys included."""
    out = []
    for table, cls in _tables(scene).items():
        for key, f in _fields(cls).items():
            kind = cases.field_kind(cls, f)
            out.append(Target(table, key, None, cls, kind, f.metadata.get("infinite", False)))
            if _is_table(kind):
                out += [Target(table, key, sub, kind, cases.field_kind(kind, g),
                               g.metadata.get("infinite", False))
                        for sub, g in _fields(kind).items()]
    return tuple(out)


@st.composite
def _target(draw, scene, data, accept=lambda t: True):
    """A key of the schema that ``accept`` takes: half the time one the file gives, else any."""
    targets = [t for t in _all_targets(scene) if accept(t)]
    present = set(_present_keys(data, scene))
    given = [t for t in targets if (t.table, t.key, t.sub) in present]
    pool = given if given and draw(st.booleans(), label="a key of the file") else targets
    return draw(st.sampled_from(pool), label="key")


def _get(doc, target, scene):
    """The TOML value of a target in a document (its default when left out)."""
    cls = _tables(scene)[target.table]
    table = doc.get(target.table)
    table = table if isinstance(table, dict) else {}
    f = _fields(cls)[target.key]
    value = table[target.key] if target.key in table else _default(cls, f)
    if target.sub is None:
        return value
    value = value if isinstance(value, dict) else {}
    g = _fields(target.cls)[target.sub]
    return value[target.sub] if target.sub in value else _default(target.cls, g)


def _set(doc, target, scene, value):
    """A copy of the document with the target set (the table and sub-table made if missing)."""
    doc = copy.deepcopy(doc)
    cls = _tables(scene)[target.table]
    if not isinstance(doc.get(target.table), dict):
        doc[target.table] = {}
    table = doc[target.table]
    if target.sub is None:
        table[target.key] = value
        return doc
    outer = table.get(target.key)
    if not isinstance(outer, dict):
        outer = _default(cls, _fields(cls)[target.key])
    outer[target.sub] = value
    table[target.key] = outer
    return doc


# ----------------------------------------------------------------------------- TOML text


def _toml_string(text):
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, datetime.date):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_string(k)} = {_toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(f"no TOML for {value!r}")


def _dumps(doc):
    """A TOML document: top-level values first, then one ``[table]`` per table."""
    lines = [f"{_toml_string(k)} = {_toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict)]
    for name, table in doc.items():
        if isinstance(table, dict):
            lines.append(f"[{_toml_string(name)}]")
            lines += [f"{_toml_string(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _canon(value):
    """A comparable form of a TOML document (types kept apart, NaN equal to NaN)."""
    if isinstance(value, dict):
        return ("table", tuple(sorted((k, _canon(v)) for k, v in value.items())))
    if isinstance(value, list):
        return ("array", tuple(_canon(v) for v in value))
    if isinstance(value, float):
        return ("float", repr(value))
    return (type(value).__name__, value)


# ----------------------------------------------------------------------------- mutations


@dataclasses.dataclass(frozen=True)
class Mutation:
    """One mutated case: the document (or the raw bytes of the file) and what must happen."""

    klass: str
    source: Path
    what: str
    data: dict | None = None
    raw: bytes | None = None
    key: str | None = None  # the key a CaseError must name (None: any)
    must_fail: bool = False


CLASSES = ("type", "shape", "sign", "zero", "huge", "tiny", "nan", "inf", "key_typo",
           "table_typo", "unknown_key", "table_removed", "table_scalar", "string", "top_level",
           "non_utf8", "toml_syntax")
"""The mutation classes (module docstring)."""

def _floats(lo, hi):
    """Floats of a valid case: a non-zero magnitude below ``cases.MAGNITUDE_RANGE[0]`` is 0."""
    return st.floats(lo, hi).map(lambda x: 0.0 if abs(x) < cases.MAGNITUDE_RANGE[0] else x)


NUMBERS = st.one_of(st.integers(-1000, 1000), st.floats(-1e3, 1e3, allow_nan=False))
TEXT = st.text(max_size=6)
NOT_NUMBER = st.one_of(TEXT, st.booleans(), st.dates(), st.just([]), st.just({}),
                       st.lists(TEXT, min_size=1, max_size=2))
"""TOML values that are not numbers (an array entry that must be refused)."""
SCALAR = st.one_of(NUMBERS, TEXT, st.booleans(), st.dates())
TYPO_CHARS = st.one_of(st.sampled_from("abcdefghijklmnopqrstuvwxyzE_-0123456789 ."),
                       st.characters(blacklist_categories=("Cs",)))


@st.composite
def _typo(draw, word):
    ops = ["insert", "case"] if word else ["insert"]
    ops += ["delete", "replace"] if word else []
    ops += ["swap"] if len(word) > 1 else []
    op = draw(st.sampled_from(ops), label="typo")
    if op == "insert":
        i = draw(st.integers(0, len(word)))
        return word[:i] + draw(TYPO_CHARS) + word[i:]
    i = draw(st.integers(0, len(word) - 1))
    if op == "delete":
        return word[:i] + word[i + 1:]
    if op == "replace":
        return word[:i] + draw(TYPO_CHARS) + word[i + 1:]
    if op == "case":
        return word[:i] + word[i].swapcase() + word[i + 1:]
    i = min(i, len(word) - 2)
    return word[:i] + word[i + 1] + word[i] + word[i + 2:]


@st.composite
def _with_bad_entry(draw, rows, cols):
    """An array (cols = 0) or a matrix of numbers with one entry that is not a number."""
    if cols == 0:
        value = draw(st.lists(NUMBERS, min_size=rows, max_size=rows))
        value[draw(st.integers(0, rows - 1))] = draw(NOT_NUMBER)
        return value
    value = [draw(st.lists(NUMBERS, min_size=cols, max_size=cols)) for _ in range(rows)]
    value[draw(st.integers(0, rows - 1))][draw(st.integers(0, cols - 1))] = draw(NOT_NUMBER)
    return value


def _matrices(shapes):
    return st.sampled_from(shapes).flatmap(lambda s: st.lists(
        st.lists(NUMBERS, min_size=s[1], max_size=s[1]), min_size=s[0], max_size=s[0]))


def _wrong_type(kind):
    """A scalar of another type than the kind's (refused by the engine's conversion)."""
    if kind is float:
        return st.one_of(TEXT, st.booleans(), st.dates())
    if kind is int:
        return st.one_of(TEXT, st.booleans(), st.dates(), st.floats(-1e3, 1e3))
    if kind is bool:
        return st.one_of(TEXT, NUMBERS, st.dates())
    if kind is str:
        return st.one_of(NUMBERS, st.booleans(), st.dates())
    if kind == "str_or_mat3":
        return st.one_of(NUMBERS, st.booleans(), st.dates())
    return SCALAR  # arrays, matrices, option tables and sub-tables


def _wrong_shape(kind):
    """An array or table where a scalar goes, a wrong length or shape, a nested wrong entry."""
    if kind in (float, int, bool, str):
        return st.one_of(st.lists(NUMBERS, max_size=3),
                         st.dictionaries(TEXT, NUMBERS, max_size=2))
    if kind == "vec3":
        return st.one_of(st.lists(NUMBERS, max_size=6).filter(lambda v: len(v) != 3),
                         _with_bad_entry(3, 0), _matrices([(3, 3)]),
                         st.dictionaries(TEXT, NUMBERS, max_size=2))
    if kind == "vector":
        return st.one_of(st.just([]), st.integers(1, 4).flatmap(lambda n: _with_bad_entry(n, 0)),
                         _matrices([(1, 1), (2, 3)]), st.dictionaries(TEXT, NUMBERS, max_size=2))
    if kind == "vector_or_empty":  # [] is a value of this kind
        return st.one_of(st.integers(1, 4).flatmap(lambda n: _with_bad_entry(n, 0)),
                         _matrices([(1, 1), (2, 3)]), st.dictionaries(TEXT, NUMBERS, max_size=2))
    if kind in ("mat3", "str_or_mat3"):
        return st.one_of(st.lists(NUMBERS, min_size=1, max_size=9),
                         _matrices([(0, 0), (2, 3), (3, 2), (3, 4), (4, 3), (1, 9)]),
                         _with_bad_entry(3, 3), st.just([[1.0, 0.0, 0.0], [0.0, 1.0], [0.0]]),
                         st.dictionaries(TEXT, NUMBERS, max_size=2))
    if kind == "rows3":
        return st.one_of(st.lists(NUMBERS, min_size=1, max_size=4),
                         _matrices([(1, 2), (2, 4), (1, 1)]),
                         st.integers(1, 3).flatmap(lambda n: _with_bad_entry(n, 3)),
                         st.dictionaries(TEXT, NUMBERS, max_size=2))
    if kind == "options":
        nested = st.one_of(st.lists(NUMBERS, max_size=2), st.dictionaries(TEXT, NUMBERS,
                                                                          max_size=2), st.dates())
        return st.one_of(st.lists(NUMBERS, max_size=3),
                         st.builds(lambda k, v: {k: v}, TEXT, nested))
    return st.lists(NUMBERS, max_size=3)  # a sub-table


def _numeric_leaves(value, kind):
    """Index paths of the numbers of a value of the kind ([] if it holds none)."""
    def number(v):
        return isinstance(v, int | float) and not isinstance(v, bool)

    if kind in (float, int):
        return [()] if number(value) else []
    if kind in ("vec3", "vector", "vector_or_empty") and isinstance(value, list):
        return [(i,) for i, v in enumerate(value) if number(v)]
    if kind in ("mat3", "str_or_mat3", "rows3") and isinstance(value, list):
        return [(i, j) for i, row in enumerate(value) if isinstance(row, list)
                for j, v in enumerate(row) if number(v)]
    if kind == "options" and isinstance(value, dict):
        return [(k,) for k, v in value.items() if number(v)]
    return []


def _put(value, index, leaf):
    if not index:
        return leaf
    value = copy.deepcopy(value)
    inner = value
    for i in index[:-1]:
        inner = inner[i]
    inner[index[-1]] = leaf
    return value


def _leaf(value, index):
    for i in index:
        value = value[i]
    return value


INT_BEYOND = (2 ** 63, -2 ** 63 - 1, 10 ** 30)
"""Integers TOML cannot hold (a parsed document can: the engine refuses them)."""


@st.composite
def _number_op(draw, op, x, *, integer, infinite):
    """(new number, must it be refused) for a number op on a leaf."""
    if op == "sign":
        return -x, False
    if op == "zero":
        return (0 if integer else 0.0), False
    if op == "nan":
        return math.nan, True
    if op == "inf":
        return draw(st.sampled_from([math.inf, -math.inf])), integer or not infinite
    if op == "huge":
        if integer:
            new = draw(st.sampled_from([2 ** 63 - 1, -2 ** 63, 10 ** 15, *INT_BEYOND]))
            return new, new in INT_BEYOND
        new = draw(st.sampled_from([1e300, -1e300, 1.7976931348623157e308, 1e200, 1e154,
                                    10 ** 400, 2 ** 62]))
        return new, new == 10 ** 400  # an integer beyond the range of a double
    # tiny
    if integer:
        return draw(st.sampled_from([1, -1])), False
    return draw(st.sampled_from([5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, 1e-12])), False


def _present_keys(data, scene):
    """(table, key, sub) of every key of the file's tables (sub-table keys included)."""
    out = []
    for table, cls in _tables(scene).items():
        doc = data.get(table)
        if not isinstance(doc, dict):
            continue
        for key, value in doc.items():
            out.append((table, key, None))
            f = _fields(cls).get(key)
            if f is not None and _is_table(cases.field_kind(cls, f)) and isinstance(value, dict):
                out += [(table, key, sub) for sub in value]
    return out


@st.composite
def _mutation(draw, scene, klass):
    """One mutation of the class on a bundled case of the scene."""
    source = draw(st.sampled_from(BUNDLED[scene]), label="bundled case")
    raw = source.read_bytes()
    data = tomllib.loads(raw.decode("utf-8"))
    tables = _tables(scene)

    def mutation(what, **kw):
        return Mutation(klass, source, what, **kw)

    if klass in ("type", "shape"):
        t = draw(_target(scene, data))
        value = draw(_wrong_type(t.kind) if klass == "type" else _wrong_shape(t.kind))
        return mutation(f"{t.name} = {value!r}", data=_set(data, t, scene, value), key=t.name,
                        must_fail=True)
    if klass in ("sign", "zero", "huge", "tiny", "nan", "inf"):
        t = draw(_target(scene, data, lambda t: t.kind not in (bool, str)
                         and not _is_table(t.kind)))
        value = _get(data, t, scene)
        leaves = _numeric_leaves(value, t.kind)
        if not leaves:  # a string for str_or_mat3, an option table of strings, an empty array
            value = copy.deepcopy(PLACEHOLDER[t.kind])
            if t.kind == "options":
                value = {**_get(data, t, scene), **value}
            leaves = _numeric_leaves(value, t.kind)
        index = draw(st.sampled_from(leaves), label="entry")
        x = _leaf(value, index)
        integer = t.kind is int or (t.kind == "options" and isinstance(x, int))
        new, must_fail = draw(_number_op(klass, x, integer=integer,
                                         infinite=t.infinite and not integer))
        key = t.name + (f".{index[0]}" if t.kind == "options" else "")
        if t.kind is int and klass in ("nan", "inf"):
            key = t.name  # a float for an integer key: refused as a whole
        return mutation(f"{key}{list(index) or ''}: {x!r} -> {new!r}",
                        data=_set(data, t, scene, _put(value, index, new)),
                        key=key if must_fail else None, must_fail=must_fail)
    if klass == "key_typo":
        present = _present_keys(data, scene)
        table, key, sub = draw(st.sampled_from(present), label="key")
        word = sub if sub is not None else key
        new = draw(_typo(word))
        assume(new != word)
        doc = copy.deepcopy(data)
        holder = doc[table] if sub is None else doc[table][key]
        holder = {(new if k == word else k): v for k, v in holder.items()}
        if sub is None:
            doc[table] = holder
            valid_names = _fields(tables[table])
            name = f"[{table}] {new}"
        else:
            doc[table][key] = holder
            kind = cases.field_kind(tables[table], _fields(tables[table])[key])
            valid_names = _fields(kind)
            name = f"[{table}] {key}.{new}"
        lands = new in valid_names
        return mutation(f"{word!r} -> {new!r} in [{table}]", data=doc,
                        key=None if lands else name, must_fail=not lands)
    if klass == "table_typo":
        old = draw(st.sampled_from(list(data)), label="table")
        new = draw(_typo(old))
        assume(new != old)
        doc = {(new if k == old else k): v for k, v in data.items()}
        lands = new in ("scene", "title", *tables)
        key = "scene" if old == "scene" else new
        return mutation(f"[{old}] -> [{new}]", data=doc, key=None if lands else key,
                        must_fail=not lands)
    if klass == "unknown_key":
        if draw(st.booleans(), label="top level"):
            name = draw(st.text(min_size=1, max_size=12).filter(
                lambda k: k not in ("scene", "title", *tables)))
            doc = {**copy.deepcopy(data), name: draw(SCALAR)}
            return mutation(f"{name!r} at the top level", data=doc, key=name, must_fail=True)
        table = draw(st.sampled_from(list(tables)), label="table")
        name = draw(st.text(min_size=1, max_size=12).filter(
            lambda k: k not in _fields(tables[table])))
        doc = copy.deepcopy(data)
        if not isinstance(doc.get(table), dict):
            doc[table] = {}
        doc[table][name] = draw(SCALAR)
        return mutation(f"{name!r} in [{table}]", data=doc, key=f"[{table}] {name}",
                        must_fail=True)
    if klass == "table_removed":
        old = draw(st.sampled_from(list(data)), label="table")
        doc = {k: v for k, v in data.items() if k != old}
        return mutation(f"[{old}] removed", data=doc, key="scene" if old == "scene" else None,
                        must_fail=old == "scene")
    if klass == "table_scalar":
        table = draw(st.sampled_from(list(tables)), label="table")
        value = draw(st.one_of(SCALAR, st.lists(NUMBERS, max_size=2),
                               st.just([{"a": 1}])))
        doc = {**copy.deepcopy(data), table: value}
        return mutation(f"[{table}] = {value!r}", data=doc, key=f"[{table}]", must_fail=True)
    if klass == "string":
        t = draw(_target(scene, data, lambda t: t.kind in (str, "str_or_mat3")))
        old = _get(data, t, scene)
        old = old if isinstance(old, str) else ""
        new = draw(st.one_of(_typo(old), st.text(max_size=8), st.just("a" * 300),
                             st.just(old + "\n"), st.just("\u2028" + old)))
        return mutation(f"{t.name}: {old!r} -> {new!r}", data=_set(data, t, scene, new))
    if klass == "top_level":
        which = draw(st.sampled_from(["scene type", "scene typo", "scene other", "title type",
                                      "title text"]), label="top level")
        doc = copy.deepcopy(data)
        if which == "scene type":
            doc["scene"] = draw(st.one_of(NUMBERS, st.booleans(), st.dates(),
                                          st.lists(NUMBERS, max_size=2), st.just({})))
            return mutation(f"scene = {doc['scene']!r}", data=doc, key="scene", must_fail=True)
        if which in ("scene typo", "scene other"):
            doc["scene"] = draw(_typo(scene) if which == "scene typo"
                                else st.sampled_from([s for s in SCENES if s != scene]))
            lands = doc["scene"] in SCENES
            return mutation(f"scene = {doc['scene']!r}", data=doc,
                            key=None if lands else "scene", must_fail=not lands)
        if which == "title type":
            doc["title"] = draw(st.one_of(NUMBERS, st.booleans(), st.dates(), st.just([])))
            return mutation(f"title = {doc['title']!r}", data=doc, key="title", must_fail=True)
        doc["title"] = draw(st.text(max_size=20))
        return mutation(f"title = {doc['title']!r}", data=doc)
    if klass == "non_utf8":
        how = draw(st.sampled_from(["byte", "latin-1", "utf-16", "bom"]), label="encoding")
        if how == "byte":
            i = draw(st.integers(0, len(raw)), label="offset")
            byte = draw(st.integers(0x80, 0xFF), label="byte")
            new = raw[:i] + bytes([byte]) + raw[i:]
        elif how == "bom":
            new = b"\xef\xbb\xbf" + raw
        else:
            new = raw.decode("utf-8").encode(how, errors="replace")
        body = new[3:] if new.startswith(b"\xef\xbb\xbf") else new
        try:
            body.decode("utf-8")
            fails = False
        except UnicodeDecodeError:
            fails = True
        return mutation(how, raw=new, key="encoding" if fails else None, must_fail=fails)
    # toml_syntax
    text = raw.decode("utf-8")
    how = draw(st.sampled_from(["insert", "delete", "truncate", "duplicate line"]), label="edit")
    i = draw(st.integers(0, max(len(text) - 1, 0)), label="offset")
    if how == "insert":
        new = text[:i] + draw(st.sampled_from(list("=[]{}\"',#\n.x1")), label="char") + text[i:]
    elif how == "delete":
        new = text[:i] + text[i + 1:]
    elif how == "truncate":
        new = text[:i]
    else:
        lines = text.splitlines(keepends=True)
        j = draw(st.integers(0, len(lines) - 1), label="line")
        new = "".join(lines[:j + 1] + [lines[j]] + lines[j + 1:])
    try:
        tomllib.loads(new)
        fails = False
    except tomllib.TOMLDecodeError:
        fails = True
    return mutation(f"{how} at {i}", raw=new.encode("utf-8"), key="TOML syntax" if fails
                    else None, must_fail=fails)


# ----------------------------------------------------------------------------- properties of a case


def _numbers(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _numbers(v)
    elif isinstance(value, float):
        yield value


def _non_finite(cls, doc, prefix):
    """Keys of a table (as plain data) holding NaN, or ±inf where the field does not allow it."""
    for name, f in _fields(cls).items():
        kind = cases.field_kind(cls, f)
        if _is_table(kind):
            yield from _non_finite(kind, doc[name], f"{prefix}{name}.")
            continue
        for x in _numbers(doc[name]):
            if math.isnan(x) or (math.isinf(x) and not f.metadata.get("infinite", False)):
                yield f"{prefix}{name} = {x}"


def _table_from_echo(cls, doc):
    """A TOML table from a table of the echo: nulls left out, option pairs and "inf" undone."""
    out = {}
    for name, f in _fields(cls).items():
        value, kind = doc[name], cases.field_kind(cls, f)
        if value is None:
            continue
        if kind == "options":
            value = dict(value)
        elif _is_table(kind):
            value = _table_from_echo(kind, value)
        elif f.metadata.get("infinite", False) and value in ("inf", "-inf"):
            value = float(value)
        out[name] = value
    return out


def _echo(case):
    """The case as summary.json echoes it (``output.summary`` applies ``output._plain``)."""
    return json.loads(json.dumps(output._plain(case.as_dict(), infinite_as_string=True),
                                 allow_nan=False))


def _from_echo(echo):
    """The case file an echoed case stands for (module docstring)."""
    doc = {"scene": echo["scene"], "title": echo["title"]}
    for name, cls in _tables(echo["scene"]).items():
        doc[name] = _table_from_echo(cls, echo[name])
    return doc


def _same(a, b):
    """Plain data equal, numbers to a few ulp (a unit direction normalised once more)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return (isinstance(b, list | tuple) and len(a) == len(b)
                and all(_same(x, y) for x, y in zip(a, b, strict=True)))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or math.isclose(a, b, rel_tol=8 * EPS, abs_tol=0.0)
    return a == b


def _check_valid_case(case):
    """A parsed case: every number finite (inf where declared); its echo reads back the same."""
    tables = _tables(case.scene)
    plain = case.as_dict()
    bad = [key for name, cls in tables.items() for key in _non_finite(cls, plain[name],
                                                                      f"[{name}] ")]
    assert not bad, f"a valid case holds non-finite numbers: {bad}"
    try:
        again = cases.parse_case(_from_echo(_echo(case)), case.path)
    except cases.CaseError as err:
        pytest.fail(f"the echo of a valid case is refused: {err}")
    assert _same(_echo(again), _echo(case)), (_echo(again), _echo(case))


def _check_message(err, path):
    """A CaseError: one line, ``FILE: KEY: expected X, found Y``, naming the file and a key."""
    text = str(err)
    assert len(text.splitlines()) == 1, repr(text)
    assert err.file == str(path) and text.startswith(f"{path}: "), text
    assert err.key and f": {cases.one_line(err.key)}: expected " in text, text
    assert ", found " in text, text


def _outcome(m, folder):
    """Parse a mutation: "CaseError" or "valid", checking what each must satisfy."""
    if m.raw is not None:
        path = folder / m.source.name
        path.write_bytes(m.raw)
    else:
        path = m.source
    try:
        case = cases.load_case(path) if m.raw is not None else cases.parse_case(m.data, str(path))
    except cases.CaseError as err:
        _check_message(err, path)
        if m.key is not None:
            assert err.key == m.key, (m.key, str(err))
        return "CaseError"
    assert not m.must_fail, f"accepted: {m.what}"
    _check_valid_case(case)
    return "valid"


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module", autouse=True)
def _tally():
    """Print the outcomes per property, scene and class at the end (visible with ``-s``)."""
    yield
    if COMM.rank > 0 or not TALLY:
        return
    print("\ngenerated inputs: property, scene, class -> outcome counts")
    rows = sorted({k[:3] for k in TALLY})
    for prop, scene, klass in rows:
        counts = {o: n for (p, s, c, o), n in TALLY.items() if (p, s, c) == (prop, scene, klass)}
        print(f"  {prop:8s} {scene:12s} {klass:14s} "
              + ", ".join(f"{o} {n}" for o, n in sorted(counts.items())))


@pytest.fixture(scope="module")
def own_folder(tmp_path_factory):
    """A folder of this rank's own (properties without a collective)."""
    return tmp_path_factory.mktemp(f"generated_rank{COMM.rank}")


@pytest.fixture(scope="module")
def shared_folder(tmp_path_factory):
    """One folder for every rank (made on rank 0, its path broadcast)."""
    path = str(tmp_path_factory.mktemp("generated_runs")) if COMM.rank == 0 else None
    return Path(COMM.bcast(path, root=0))


def _cli(argv):
    """``cli.main`` in-process: (status, stdout, stderr) of this rank."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(argv)
    return status, out.getvalue(), err.getvalue()


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


RUN = set()
"""The case files that ran as they must (drawn again, they are not run again; a failing one is,
so that hypothesis sees it fail again when it replays it)."""

SERIAL = itertools.count()
"""Example folders (the same sequence on every rank: both draw the same examples)."""


# ----------------------------------------------------------------------------- 1. mutations


@pytest.mark.parametrize("scene", SCENES)
def test_every_kind_of_the_schema_has_values_here(scene):
    """A field kind added to the engine needs its wrong and mutated values here first."""
    assert BUNDLED[scene], f"no bundled case of scene {scene!r} to mutate"
    kinds = {t.kind for t in _all_targets(scene)}
    unknown = [k for k in kinds if not _is_table(k) and k not in PLACEHOLDER]
    assert not unknown, unknown


@pytest.mark.skip_in_parallel
@pytest.mark.parametrize("klass", CLASSES)
@pytest.mark.parametrize("scene", SCENES)
@settings(max_examples=40, suppress_health_check=[HealthCheck.too_slow], **COMMON)
@given(data=st.data())
def test_a_mutated_case_is_a_case_or_one_line_naming_file_and_key(scene, klass, data,
                                                                  own_folder):
    m = data.draw(_mutation(scene, klass), label="mutation")
    outcome = _outcome(m, own_folder)
    event(outcome)
    TALLY["parse", scene, m.klass, outcome] += 1


@settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow], **COMMON)
@given(data=st.data())
def test_cli_refuses_a_mutated_case_in_one_line_and_writes_nothing(data, own_folder):
    scene = data.draw(st.sampled_from(SCENES), label="scene")
    klass = data.draw(st.sampled_from(CLASSES), label="class")
    m = data.draw(_mutation(scene, klass), label="mutation")
    if m.raw is None:
        raw = _dumps(m.data).encode("utf-8")
        # the text must hold the same document (integers beyond 64 bits have no TOML)
        assume(_canon(tomllib.loads(raw.decode("utf-8"))) == _canon(m.data))
    else:
        raw = m.raw
    folder = own_folder / f"cli{next(SERIAL)}"
    folder.mkdir()
    path = folder / "case.toml"
    path.write_bytes(raw)
    try:
        cases.load_case(path)
        line = None
    except cases.CaseError as err:
        line = f"fenicsvoid: error: {err}"
    commands = [["check", str(path)]]
    if line is not None:
        commands.append(["run", str(path), "--out", str(folder / "out")])
    for argv in commands:
        status, out, err = _cli(argv)
        if line is None:
            assert (status, err) == (0, ""), (argv, status, err)
            TALLY["cli", scene, m.klass, "valid"] += 1
            continue
        assert status == 2, (argv, status, err)
        assert err.splitlines() == ([line] if COMM.rank == 0 else []), (argv, err)
        assert out == "", (argv, out)
        assert _listing(folder) == ["case.toml"], (argv, _listing(folder))
        TALLY["cli", scene, m.klass, f"exit 2 ({argv[0]})"] += 1
    event(f"{m.klass}: {'valid' if line is None else 'exit 2'}")


# ----------------------------------------------------------------------------- 2. valid runs


def _log_uniform(lo, hi, steps=6000):
    """lo·(hi/lo)^(k/steps) for an integer k: spread over the decades, both ends included."""
    return st.integers(0, steps).map(lambda k: lo * (hi / lo) ** (k / steps))


def _in_plane(flow_type):
    return bool(np.any(kinematics.in_plane_gradient(kinematics.velocity_gradient(flow_type, 1.0,
                                                                                 1.0))))


PLANAR_TYPES = [t for t in kinematics.FLOW_TYPES if _in_plane(t)]
"""Flow types with shear or strain in the (X2, X3) plane (what the 2D ellipse sees)."""


@st.composite
def _flow(draw, *, planar, closed=False):
    """A flow by type or a custom trace-free L; ``closed``: L12 = L13 = L21 = L31 = 0."""
    kind = draw(st.sampled_from([*(PLANAR_TYPES if planar else kinematics.FLOW_TYPES),
                                 "custom"]), label="flow")
    if kind != "custom":
        return {"type": kind, "shear_rate": draw(_log_uniform(0.1, 10.0)),
                "shear_to_extension": draw(_log_uniform(0.1, 10.0))}
    rate = draw(_log_uniform(0.1, 10.0))
    e = [rate * x for x in draw(st.lists(_floats(-1.0, 1.0), min_size=8, max_size=8))]
    # L32 = ±(0.1..1)·rate: L ≠ 0 and an in-plane deviator; L33 makes the trace exactly 0
    e[7] = rate * draw(_floats(0.1, 1.0)) * draw(st.sampled_from([1.0, -1.0]))
    if closed:  # the flows of Jeffery's closed form (types all have them)
        e[1] = e[2] = e[3] = e[6] = 0.0
    L = [[e[0], e[1], e[2]], [e[3], e[4], e[5]], [e[6], e[7], -(e[0] + e[4])]]
    return {"type": "custom", "L": L}


@st.composite
def _axis(draw, *, planar):
    """A non-zero axis of any length (normalised on input); in the (X2, X3) plane if planar."""
    phi = draw(_floats(-math.pi, math.pi))
    theta = math.pi / 2 if planar else draw(_floats(0.0, math.pi))
    scale = draw(_log_uniform(1e-3, 1e3))
    p = [math.cos(theta), math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi)]
    return [0.0 if planar and i == 0 else scale * x for i, x in enumerate(p)]


@st.composite
def _jeffery_case(draw):
    method = draw(st.sampled_from(["auto", "closed", "rk4", "ivp"]), label="method")
    # the closed form needs a spheroid and L12 = L13 = L21 = L31 = 0 (refused otherwise)
    shape = "spheroid" if method == "closed" else draw(st.sampled_from(["spheroid", "ellipse"]),
                                                       label="shape")
    planar = shape == "ellipse"
    particle = {"shape": shape, "aspect_ratio": draw(_log_uniform(1e-3, 1e3)),
                "semi_minor": draw(_log_uniform(1e-7, 1e-3))}
    how = draw(st.sampled_from(["default", "angles", "direction"]), label="orientation")
    if how == "angles":
        theta = (draw(st.sampled_from([-math.pi / 2, math.pi / 2])) if planar
                 else draw(_floats(-math.pi, math.pi)))
        particle["orientation"] = [draw(_floats(-math.pi, math.pi)), theta,
                                   draw(_floats(-math.pi, math.pi))]
    elif how == "direction":
        particle["direction"] = draw(_axis(planar=planar))
    t_end = draw(_floats(0.01, 5.0))
    time = {"t_end": t_end, "stall_tolerance": draw(_log_uniform(1e-8, 1e-2))}
    step = draw(st.sampled_from(["auto", "dt", "n_steps"]), label="step")
    if step == "dt":
        time["dt"] = t_end / draw(st.integers(1, 50))
    elif step == "n_steps":
        time["n_steps"] = draw(st.integers(1, 50))
    jeffery = {"method": method,
               "integral_upper": draw(st.one_of(st.just(math.inf), _floats(2.0, 1e3))),
               "optimise": draw(st.booleans()), "surface_points": draw(st.integers(8, 64))}
    return {"scene": "jeffery", "title": "generated",
            "flow": draw(_flow(planar=planar, closed=method == "closed")),
            "particle": particle,
            "fluid": {"model": "newtonian", "viscosity": draw(_log_uniform(1e-3, 1e5)),
                      "reference_pressure": draw(_floats(-1e5, 1e5))},
            "time": time, "jeffery": jeffery, "output": {"figures": False}}


def _closure_defined(name, dim):
    try:
        closures.closure(name, dim=dim)
    except ValueError:
        return False
    return True


CLOSURES = {dim: [n for n in closures.CLOSURES if _closure_defined(n, dim)] for dim in (2, 3)}
"""Closures of the registry defined in each dimension."""


@st.composite
def _orientation_tensor(draw, dim):
    """A symmetric tensor with unit trace and eigenvalues in [0, 1] (in the plane for 2D)."""
    if dim == 2:
        lam = draw(_floats(0.0, 1.0))
        angle = draw(_floats(-math.pi, math.pi))
        c, s = math.cos(angle), math.sin(angle)
        off = (2 * lam - 1) * c * s
        return [[0.0, 0.0, 0.0], [0.0, lam * c * c + (1 - lam) * s * s, off],
                [0.0, off, lam * s * s + (1 - lam) * c * c]]
    lam = np.array(draw(st.lists(_floats(0.0, 1.0), min_size=3, max_size=3))) + 1e-3
    q = np.array(draw(st.lists(_floats(-1.0, 1.0), min_size=4, max_size=4))) + [1, 0, 0, 0]
    w, x, y, z = q / np.linalg.norm(q) if np.linalg.norm(q) > 1e-3 else (1.0, 0.0, 0.0, 0.0)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    a = R @ np.diag(lam) @ R.T
    a = 0.5 * (a + a.T)
    return (a / np.trace(a)).tolist()


@st.composite
def _orientation_case(draw):
    dim = draw(st.sampled_from([2, 3]), label="dimension")
    model = draw(st.sampled_from(list(models.MODELS)), label="model")
    opts = {"model": model, "closure": draw(st.sampled_from(CLOSURES[dim]), label="closure"),
            "dimension": dim}
    shape = draw(st.sampled_from(["default", "aspect_ratio", "shape_factor"]), label="shape")
    if shape == "aspect_ratio":
        opts["aspect_ratio"] = draw(_log_uniform(1e-3, 1e3))
    elif shape == "shape_factor":
        opts["shape_factor"] = draw(_floats(-1.0, 1.0))
    if "C_I" in models.model_parameters(model) and draw(st.booleans(), label="C_I"):
        opts["C_I"] = draw(_floats(1e-4, 0.05))
    if draw(st.booleans(), label="initial tensor"):
        opts["initial"] = draw(_orientation_tensor(dim))
    opts["max_iterations"] = draw(st.integers(5, 20))  # a Newton failure ends sooner
    doc = {"scene": "orientation", "title": "generated", "flow": draw(_flow(planar=dim == 2)),
           "orientation": opts, "output": {"figures": False}}
    if draw(st.booleans(), label="transient"):
        opts["transient"] = True
        t_end = draw(_floats(0.05, 3.0))
        doc["time"] = {"t_end": t_end}
        if draw(st.booleans(), label="RK4"):
            doc["time"]["dt"] = t_end / draw(st.integers(1, 40))
    return doc


@st.composite
def _microct_case(draw):
    synthetic = {"size": draw(st.integers(8, 20)), "fibre_fraction": draw(_floats(0.0, 0.1)),
                 "void_fraction": draw(st.sampled_from([0.0, 0.01, 0.03])),
                 "noise": draw(_floats(0.0, 0.05)), "blur": draw(_floats(0.0, 1.0)),
                 "orientation": draw(st.sampled_from(list(microct_parameters.NAMED_ORIENTATIONS))),
                 "aspect_ratio": draw(st.sampled_from([0.0, 3.0, 8.0])),
                 "seed": draw(st.integers(0, 2 ** 31)),
                 # voids of 1-6 voxels (the defaults, up to 15 voxels, do not fit 8-20 voxels)
                 "tip_void_diameter": draw(_floats(2.8e-6, 8.4e-6)),
                 "flank_void_diameter": draw(_floats(1.4e-6, 5.6e-6)),
                 "matrix_void_diameter": draw(_floats(1.4e-6, 4.2e-6)),
                 "void_shares": draw(st.sampled_from([[0.9, 0.07, 0.03], [0.0, 0.0, 1.0],
                                                      [0.5, 0.25, 0.25]]))}
    segmentation = {"method": draw(st.sampled_from(microct_parameters.THRESHOLD_METHODS)),
                    "rve_divisions": [1.0]}
    # the scene's rules: tip and flank voids sit on fibres; k-means and multi-Otsu make three
    # classes, which a bead without noise or blur has only with both fibres and voids
    if synthetic["void_fraction"] > 0 and synthetic["fibre_fraction"] == 0:
        synthetic["void_shares"] = [0.0, 0.0, 1.0]
    if (segmentation["method"] != "min_error" and synthetic["noise"] == synthetic["blur"] == 0
            and not (synthetic["fibre_fraction"] > 0 and synthetic["void_fraction"] > 0)):
        synthetic["noise"] = 0.02
    return {"scene": "microct", "title": "generated", "synthetic": synthetic,
            "segmentation": segmentation, "output": {"figures": False}}


VALID = {"jeffery": _jeffery_case(), "orientation": _orientation_case(),
         "microct": _microct_case()}
"""Strategies of random valid small cases of the cheap scenes."""


def _finite_json(path):
    """summary.json with every number finite or null (NaN/Infinity are refused here)."""
    def refuse(constant):
        raise ValueError(f"{path.name}: non-finite number {constant}")

    doc = json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)
    bad = [x for x in _numbers(doc) if not math.isfinite(x)]
    assert not bad, bad
    return doc


def _run_problems(status, err, folder, out):
    """What is wrong with a finished run on this rank ([] if nothing)."""
    if COMM.rank > 0:
        return [] if status in (0, 3) and err == "" else [f"rank {COMM.rank}: {status} {err}"]
    if status not in (0, 3):
        return [f"exit {status}: {err}"]
    if status == 3:
        lines = err.splitlines()
        problems = [] if len(lines) == 1 and lines[0].startswith("fenicsvoid: run failed: ") \
            else [f"exit 3 without one line: {err!r}"]
        if _listing(folder) != ["case.toml"]:
            problems.append(f"left after exit 3: {_listing(folder)}")
        return problems
    problems = []
    if _listing(folder) != ["case.toml", "out"]:
        problems.append(f"beside the results: {_listing(folder)}")
    names = set(_listing(out))
    if not {"summary.json", output.MARKER} <= names:
        problems.append(f"results folder holds {sorted(names)}")
        return problems
    try:
        doc = _finite_json(out / "summary.json")
        again = cases.parse_case(_from_echo(doc["case"]), folder / "case.toml")
        if not _same(_echo(again), doc["case"]):
            problems.append(f"echoed case reads back otherwise: {_echo(again)} != {doc['case']}")
    except (AssertionError, ValueError) as exc:
        problems.append(f"summary.json: {exc}")
    return problems


def _above_underflow(value):
    """A drawn valid case with every non-zero |x| < ``cases.MAGNITUDE_RANGE[0]`` set to 0.

    Products and normalisations in the generators (rate × entry, a normalised axis) can fall
    below the engine's smallest magnitude; such a number means 0 in every table.
    """
    if isinstance(value, dict):
        return {k: _above_underflow(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_above_underflow(v) for v in value]
    if isinstance(value, float) and 0.0 < abs(value) < cases.MAGNITUDE_RANGE[0]:
        return 0.0
    return value


def _run_valid_case(scene, data, root):
    """Run a drawn case (-q: a failure is one line) on every rank; every rank asserts on the
    problems of all (docstring)."""
    doc = _above_underflow(data.draw(VALID[scene], label="case"))
    text = _dumps(doc)
    if text in RUN:  # passed before (every rank draws the same: no rank runs it alone)
        event("drawn before")
        return
    folder = root / f"{scene}{next(SERIAL)}"
    path, out = folder / "case.toml", folder / "out"
    if COMM.rank == 0:
        folder.mkdir()
        path.write_text(text, encoding="utf-8")
    COMM.barrier()
    try:
        status, _, err = _cli(["run", str(path), "--out", str(out), "-q"])
    except Exception:  # a bug (exit status 1): judged below, on every rank
        status, err = 1, traceback.format_exc()
    problems = _run_problems(status, err, folder, out)
    statuses = COMM.allgather(status)
    problems = [p for ps in COMM.allgather(problems) for p in ps]
    if len(set(statuses)) > 1:
        problems.append(f"ranks disagree: {statuses}")
    TALLY["run", scene, "valid", f"exit {status}"] += 1
    event(f"exit {status}")
    assert not problems, (text, problems)
    RUN.add(text)


RUNS = {"suppress_health_check": [HealthCheck.too_slow], **COMMON}
"""Settings of the run properties (the first example of a scene imports it: too_slow)."""


@settings(max_examples=40, **RUNS)  # about 0.05 s a case
@given(data=st.data())
def test_a_random_valid_jeffery_case_runs_or_fails_in_one_line(data, shared_folder):
    _run_valid_case("jeffery", data, shared_folder)


@settings(max_examples=20, **RUNS)  # 0.1-3 s a case (a failing Newton tries several guesses)
@given(data=st.data())
def test_a_random_valid_orientation_case_runs_or_fails_in_one_line(data, shared_folder):
    _run_valid_case("orientation", data, shared_folder)


@settings(max_examples=30, **RUNS)  # 0.1-0.4 s a bead
@given(data=st.data())
def test_a_random_valid_microct_bead_runs_or_fails_in_one_line(data, shared_folder):
    _run_valid_case("microct", data, shared_folder)
