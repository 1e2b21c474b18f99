# SPDX-License-Identifier: MIT
r"""Case files: TOML → validated, frozen dataclasses (the user contract of DESIGN.md).

This module is the validation engine and the scene registry; the tables themselves live with
their scenes. A case file names its ``scene`` and holds one table per concern. :data:`SCENES`
maps each scene to its package; ``<package>.case`` provides ``TABLES`` (table name → frozen
dataclass) and ``check(case)`` (the rules between tables), ``<package>.scene`` provides
``run(case, comm)``. Both are imported only when a case of that scene is read or run, and no
case module imports dolfinx. Tables that several scenes share (``[flow]``, ``[particle]``,
``[time]``, ``[output]``, ``[fluid]``) are in :mod:`fenicsvoid.case_tables`.

Every key is checked before anything runs: an unknown key (a likely typo), a missing key, a
wrong type or a value outside its range raises :class:`CaseError`, which names the file, the
key, what was expected and what was found. The CLI turns it into exit status 2 and writes
nothing. A table's ``__post_init__`` raises :class:`Invalid` (key, expected, found); the
builder adds the file and the table.

Choices the design leaves open:

* Integers are accepted where a real number is expected; booleans never are. Integers are
  64-bit (the TOML range); a real number must fit a double.
* Every number is finite: NaN and ±inf are refused wherever a number is read (reals, arrays,
  matrices, rows, the numbers of option tables and of sub-tables), with the key, "a finite
  number" and what was found. A field declares ``field(..., infinite=True)`` where inf means
  something (``[jeffery] integral_upper = inf``: the exact integrals); NaN is refused there too.
* Every non-zero number has a magnitude in :data:`MAGNITUDE_RANGE` (1e-100 to 1e100): beyond it
  the checks' own arithmetic (norms, mass balances, budgets) overflows or underflows.
* Tables and keys a scene does not read are errors, not warnings: a misspelt key would otherwise
  silently fall back to its default.
* A case file is UTF-8 text (a UTF-8 byte-order mark is accepted); another encoding is refused
  with the offset of the first byte that is not UTF-8.
* A :class:`CaseError` message is one line: line breaks and other unprintable characters of a
  key, a value or a file name (TOML strings and quoted keys may hold them) are shown escaped,
  as Python writes them (``\n``, ``\u2028``).
"""

import codecs
import dataclasses
import difflib
import importlib
import math
import tomllib
import typing
from pathlib import Path

SCENES = {"jeffery": "fenicsvoid.jeffery", "orientation": "fenicsvoid.orientation",
          "fibre": "fenicsvoid.fibre", "microct": "fenicsvoid.microct",
          "rve": "fenicsvoid.homogenization", "deposition": "fenicsvoid.deposition",
          "multiscale": "fenicsvoid.coupling", "gated_disk": "fenicsvoid.gated_disk"}
"""Scene name → package: ``<package>.case`` has ``TABLES`` and ``check``, ``<package>.scene`` has
``run``. Adding a scene adds one line here."""

MAGNITUDE_RANGE = (1e-100, 1e100)
"""Magnitudes a number of a case may have (besides 0): every input of the scenes, in SI, lies
far inside, and products of three such numbers stay finite in double precision (a shear rate of
1e300 s⁻¹ or a speed of 5e-324 m/s would overflow or divide to inf inside the checks)."""

_INT_LIMIT = 2 ** 63
"""TOML integers are 64-bit (signed)."""


def one_line(text):
    r"""``str(text)`` with line breaks and other unprintable characters escaped (``\n``, ``\x1c``).

    A key, a string value or a file name may hold them (TOML escapes such as ``"a\nb"``);
    escaped, a message stays one line on a terminal.
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


class CaseError(ValueError):
    """A case file that cannot be run, with file, key, expectation and finding.

    The attributes keep what was given; the message is one line (:func:`one_line`).
    """

    def __init__(self, file, key, expected, found):
        self.file, self.key, self.expected, self.found = str(file), key, expected, found
        super().__init__(f"{one_line(self.file)}: {one_line(key)}: expected "
                         f"{one_line(expected)}, found {one_line(found)}")


class Invalid(Exception):
    """An invalid value in a table, raised by its ``__post_init__``.

    The builder adds the file and the table name to make it a :class:`CaseError`.

    Args:
        key: the key within the table.
        expected: what the key should hold.
        found: what it holds.
    """

    def __init__(self, key, expected, found):
        super().__init__(key)
        self.key, self.expected, self.found = key, expected, found


def describe(value):
    """Short description of a TOML value for error messages, e.g. ``'six' (string)``."""
    kind = {bool: "boolean", int: "integer", float: "number", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({kind})"


def library_error(err):
    """Turn a library ValueError "key: expected X, found Y" into an :class:`Invalid`."""
    text = str(err)
    key, _, rest = text.partition(": ")
    expected, _, found = rest.partition(", found ")
    return Invalid(key, expected.removeprefix("expected ") or text, found or "")


def keyed_error(err, expected, *, default_key="model"):
    """An :class:`Invalid` for a library ValueError whose text starts with ``"key: "``.

    Args:
        err: the ValueError of a library validator (a law, a model).
        expected: what the key should hold, for the message.
        default_key: the key when the text names none.

    Returns:
        :class:`Invalid` with the key the text names and the whole text as the finding.
    """
    text = str(err)
    key = text.split(":", 1)[0] if ":" in text else default_key
    return Invalid(key, expected, text)


def field(default=dataclasses.MISSING, *, kind=None, unit="", infinite=False):
    """A case-table field.

    Args:
        default: the value when the key is left out (no default: the key is required).
        kind: overrides the annotation: ``float``, ``int``, ``bool``, ``str``, ``"vec3"``,
            ``"mat3"``, ``"vector"``, ``"vector_or_empty"``, ``"rows3"``, ``"options"``,
            ``"str_or_mat3"`` or a
            dataclass (a sub-table).
        unit: the unit of the value (documentation).
        infinite: ±inf is a meaningful value of this key (NaN never is).

    Returns:
        A :func:`dataclasses.field`.
    """
    return dataclasses.field(default=default,
                             metadata={"kind": kind, "unit": unit, "infinite": infinite})


def _number(value, key, *, infinite=False, where=""):
    """A TOML number as a finite float (or ±inf where ``infinite``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise Invalid(key, "a number", describe(value))
    try:
        number = float(value)
    except OverflowError:
        raise Invalid(key, "a finite number", f"{str(value)[:20]}... (an integer beyond the "
                      f"range of a double){where}") from None
    if math.isnan(number) or (math.isinf(number) and not infinite):
        expected = "a number (inf allowed), not nan" if infinite else "a finite number"
        raise Invalid(key, expected, f"{number}{where}")
    if math.isfinite(number) and number != 0.0 and not (
            MAGNITUDE_RANGE[0] <= abs(number) <= MAGNITUDE_RANGE[1]):
        raise Invalid(key, f"a number of magnitude in [{MAGNITUDE_RANGE[0]:g}, "
                      f"{MAGNITUDE_RANGE[1]:g}] (or 0)", f"{number!r}{where}")
    return number


def _integer(value, key):
    if isinstance(value, bool) or not isinstance(value, int):
        raise Invalid(key, "an integer", describe(value))
    if not -_INT_LIMIT <= value < _INT_LIMIT:
        raise Invalid(key, "a 64-bit integer", f"{str(value)[:20]}... ({len(str(value))} digits)")
    return value


def _numbers(values, key, infinite, prefix=""):
    return tuple(_number(v, key, infinite=infinite, where=f" (entry {prefix}[{i}])")
                 for i, v in enumerate(values))


def _matrix(rows, key, infinite):
    return tuple(_numbers(row, key, infinite, prefix=f"[{i}]") for i, row in enumerate(rows))


def convert(value, kind, key, *, infinite=False):
    """Convert a TOML value to a field's kind (see :func:`field`), refusing non-finite numbers.

    Args:
        value: the TOML value.
        kind: the field's kind.
        key: the key (for messages).
        infinite: ±inf is allowed.

    Returns:
        The value: float, int, bool, str, tuples of floats, sorted option pairs or a sub-table.

    Raises:
        Invalid: the value does not have the kind, or a number is not finite.
    """
    if kind is float:
        return _number(value, key, infinite=infinite)
    if kind is int:
        return _integer(value, key)
    if kind is bool:
        if not isinstance(value, bool):
            raise Invalid(key, "true or false", describe(value))
        return value
    if kind is str:
        if not isinstance(value, str):
            raise Invalid(key, "a string", describe(value))
        return value
    if kind == "vec3":
        if not isinstance(value, list) or len(value) != 3:
            raise Invalid(key, "an array of 3 numbers", describe(value))
        return _numbers(value, key, infinite)
    if kind == "vector":
        if not isinstance(value, list) or not value:
            raise Invalid(key, "an array of numbers", describe(value))
        return _numbers(value, key, infinite)
    if kind == "vector_or_empty":
        if not isinstance(value, list):
            raise Invalid(key, "an array of numbers (possibly empty)", describe(value))
        return _numbers(value, key, infinite)
    if kind == "str_or_mat3":
        if isinstance(value, str):
            return value
        return convert(value, "mat3", key, infinite=infinite)
    if kind == "options":
        if not isinstance(value, dict) or not all(
                isinstance(v, str | int | float | bool) for v in value.values()):
            raise Invalid(key, "a table of PETSc options (name = string, number or boolean)",
                          describe(value))
        for name, v in value.items():
            if isinstance(v, float):
                _number(v, f"{key}.{name}", infinite=infinite)
            elif isinstance(v, int) and not isinstance(v, bool):
                _integer(v, f"{key}.{name}")
        return tuple(sorted(value.items()))
    if kind == "rows3":
        if (not isinstance(value, list)
                or not all(isinstance(r, list) and len(r) == 3 for r in value)):
            raise Invalid(key, "an array of [a, b, c] triples", describe(value))
        return _matrix(value, key, infinite)
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):  # a sub-table (rve materials)
        try:
            return build(kind, value, file="", table=key)
        except CaseError as err:
            raise Invalid(err.key.replace(f"[{key}] ", f"{key}.").replace(f"[{key}]", key),
                          err.expected, err.found) from None
    if kind == "mat3":
        if (not isinstance(value, list) or len(value) != 3
                or not all(isinstance(r, list) and len(r) == 3 for r in value)):
            raise Invalid(key, "a 3×3 array of numbers [[..], [..], [..]]", describe(value))
        return _matrix(value, key, infinite)
    raise TypeError(f"unknown field kind {kind!r}")  # programming error, not user input


def field_kind(cls, f):
    """The kind of a dataclass field of a table: its ``kind`` metadata, else its annotation."""
    return f.metadata.get("kind") or typing.get_type_hints(cls)[f.name]


def build(cls, data, *, file, table):
    """Build the frozen dataclass ``cls`` from a TOML table, checking every key.

    Args:
        cls: the table's dataclass.
        data: the TOML table (a dict).
        file: the case file (for messages).
        table: the table's name.

    Returns:
        The table.

    Raises:
        CaseError: not a table, an unknown or missing key, or an invalid value.
    """
    where = f"[{table}]"
    if not isinstance(data, dict):
        raise CaseError(file, where, "a table", describe(data))
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(key, fields, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise CaseError(file, f"{where} {key}", f"one of the keys {', '.join(fields)}",
                            f"unknown key '{key}'{hint}")
    values = {}
    try:
        for name, f in fields.items():
            if name not in data:
                if f.default is dataclasses.MISSING:
                    raise Invalid(name, "this key to be given", "nothing (missing key)")
                continue
            values[name] = convert(data[name], field_kind(cls, f), name,
                                   infinite=f.metadata.get("infinite", False))
        return cls(**values)
    except Invalid as err:
        raise CaseError(file, f"{where} {err.key}", err.expected, err.found) from None


# --------------------------------------------------------------------------- registry


def case_module(scene):
    """The module ``<package>.case`` of a scene of :data:`SCENES` (``TABLES``, ``check``)."""
    return importlib.import_module(f"{SCENES[scene]}.case")


def scene_module_name(scene):
    """The name of the module exposing ``run(case, comm) -> Result`` for a scene."""
    return f"{SCENES[scene]}.scene"


@dataclasses.dataclass(frozen=True)
class Case:
    """A validated case: scene, title, one frozen table per concern, and the file it came from."""

    scene: str
    title: str
    tables: dict
    path: str

    def __getattr__(self, name):
        tables = self.__dict__.get("tables", {})
        if name in tables:
            return tables[name]
        raise AttributeError(name)

    def as_dict(self):
        """The case as plain data (defaults filled in), for the summary's echo."""
        out = {"scene": self.scene, "title": self.title}
        out.update({name: dataclasses.asdict(table) for name, table in self.tables.items()})
        return out


def parse_case(data, path="<case>"):
    """Validate a parsed TOML document into a :class:`Case`.

    Args:
        data: the TOML document as a dict.
        path: file name used in error messages.

    Returns:
        The validated case.

    Raises:
        CaseError: on the first problem found.
    """
    if "scene" not in data:
        raise CaseError(path, "scene", f"one of {', '.join(SCENES)}", "nothing (missing key)")
    scene = data["scene"]
    if not isinstance(scene, str):
        raise CaseError(path, "scene", "a string", describe(scene))
    if scene not in SCENES:
        close = difflib.get_close_matches(scene, SCENES, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise CaseError(path, "scene", f"one of {', '.join(SCENES)}", f"'{scene}'{hint}")
    title = data.get("title", "")
    if not isinstance(title, str):
        raise CaseError(path, "title", "a string", describe(title))
    module = case_module(scene)
    allowed = module.TABLES
    for key in data:
        if key not in ("scene", "title", *allowed):
            close = difflib.get_close_matches(key, allowed, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise CaseError(path, key, f"one of scene, title, {', '.join(allowed)} for scene "
                            f"'{scene}'", f"unknown key '{key}'{hint}")
    tables = {name: build(cls, data.get(name, {}), file=path, table=name)
              for name, cls in allowed.items()}
    case = Case(scene=scene, title=title, tables=tables, path=str(path))
    module.check(case)
    return case


def _read_text(path):
    """The text of a case file (UTF-8, with or without a byte-order mark)."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        expected = "a readable TOML case file"
        if len(path.parts) == 1 and not path.exists():
            expected += " or the name of a bundled case (fenicsvoid cases)"
        raise CaseError(path, "file", expected, err.strerror or str(err)) from None
    skip = len(codecs.BOM_UTF8) if raw.startswith(codecs.BOM_UTF8) else 0
    try:
        return raw[skip:].decode("utf-8")
    except UnicodeDecodeError as err:
        offset = skip + err.start
        raise CaseError(path, "encoding", "UTF-8 text", f"a byte 0x{raw[offset]:02x} that is not "
                        f"UTF-8 at byte offset {offset} (save the file as UTF-8)") from None


def read_document(path):
    """The TOML document of a case file, as a dict (not validated).

    Raises:
        CaseError: unreadable file, not UTF-8, or invalid TOML.
    """
    path = Path(path)
    text = _read_text(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(path, "TOML syntax", "valid TOML", str(err)) from None


def load_case(path):
    """Read and validate a case file.

    Args:
        path: a TOML case file.

    Returns:
        The validated :class:`Case`.

    Raises:
        CaseError: unreadable file, not UTF-8, invalid TOML, or an invalid case.
    """
    return parse_case(read_document(path), Path(path))


def bundled_folder():
    """The folder of the case files shipped with the package (``cases/`` in the repository)."""
    return Path(__file__).resolve().parent / "case_files"


def find_case(argument):
    """The case file a command names: a path, or the name of a bundled case.

    A file that exists is used as it is. Otherwise a bare name (no folder), with or without
    ``.toml``, names a bundled case (:func:`bundled_cases`), also when a folder of that name
    is in the working folder (the results of ``--out NAME``, say). Anything else comes back as
    a path, for :func:`load_case` to refuse.
    """
    path = Path(argument)
    if path.is_file() or len(path.parts) != 1:
        return path
    bundled = bundled_folder() / (path.name if path.suffix == ".toml" else f"{path.name}.toml")
    return bundled if bundled.is_file() else path


def bundled_cases():
    """The case files shipped with the package, as (path, scene, title), sorted by name."""
    out = []
    for path in sorted(bundled_folder().glob("*.toml")):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            data = {}
        out.append((path, str(data.get("scene", "?")), str(data.get("title", ""))))
    return out
