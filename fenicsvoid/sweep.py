# SPDX-License-Identifier: MIT
"""Case keys set from the command line, and ensembles over several values of them.

``fenicsvoid run CASE --set KEY=VALUE`` changes one key of the case file for this run, before
the case is checked: ``KEY`` is the dotted path of the key (``orientation.C_I``,
``materials.fibre.E``, ``title``); ``VALUE`` is a TOML value (``0.01``, ``true``,
``[1.0, 0.0]``, ``"SS"``), and a bare word that is not one is taken as a string
(``flow.type=SS``). A table the case file lacks is created (``output.figures=false``).

Several values, separated by commas outside brackets and quotes, make an **ensemble**:
``--set orientation.C_I=0.001,0.01,0.1 --set orientation.aspect_ratio=6,20`` runs the six
members of the grid (every combination, the first key slowest). Every member is checked before
any of them runs. The ranks of ``mpirun`` are split into sub-communicators, one per member as
long as there are ranks (``min(ranks, members)`` groups; a group runs its members one after
the other). The results folder holds one results folder per member (``000_C_I=0.001_...``),
the table ``ensemble.csv`` (a row per member: the keys set, its status, wall time, and the
scene's headline results, :data:`fenicsvoid.console.HEADLINES`, each numeric column's header
``name [unit]`` as in every CSV of a run; the member, key and status columns are text) and
``ensemble.json`` (the same with the settings and every member's folder). A member that fails
(a solver failure) is a row with its reason; the others still run, and the command then exits
with status 3.
"""

import csv
import itertools
import json
import re
import time
import tomllib
from pathlib import Path

from fenicsvoid import cases

__all__ = ["Setting", "apply", "member_name", "members", "parse_setting", "parse_values",
           "repeated_keys"]

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z_][A-Za-z0-9_-]*)*$")


class Setting:
    """One ``--set KEY=VALUES`` argument: the key's path and its values (one or several)."""

    def __init__(self, key, values):
        self.key, self.values = key, list(values)

    @property
    def path(self):
        """The key as a tuple of table names and the key's own name."""
        return tuple(self.key.split("."))

    def __repr__(self):
        return f"Setting({self.key!r}, {self.values!r})"


def _split(text):
    """Split at commas outside brackets, braces and quotes."""
    parts, depth, quote, start = [], 0, None, 0
    for k, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _value(text):
    """A TOML value, or the text itself as a string if it is a bare word."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z0-9_.+-]+", text) and not re.fullmatch(r"[-+.0-9]+", text):
            return text
        raise ValueError(f"{text!r} is not a TOML value (quote strings: '\"text\"')") from None


def parse_values(text):
    """The values of ``VALUES`` (one or several, comma-separated): a list."""
    parts = _split(text)
    if any(p == "" for p in parts):
        raise ValueError(f"{text!r}: an empty value")
    return [_value(p) for p in parts]


def parse_setting(text):
    """A :class:`Setting` from ``KEY=VALUES``.

    Raises:
        ValueError: no ``=``, a key that is not a dotted name, or a value that is not TOML.
    """
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep:
        raise ValueError(f"{text!r}: expected KEY=VALUE")
    if not _KEY.match(key):
        raise ValueError(f"{key!r}: expected a dotted key such as orientation.C_I")
    return Setting(key, parse_values(values.strip()))


def apply(data, key, value):
    """Set the dotted ``key`` of a TOML document (a dict, changed in place) to ``value``.

    Raises:
        ValueError: a part of the path that is a value, not a table.
    """
    parts = key.split(".")
    table = data
    for depth, name in enumerate(parts[:-1]):
        table = table.setdefault(name, {})
        if not isinstance(table, dict):
            raise ValueError(f"{'.'.join(parts[:depth + 1])} is a value, not a table")
    if isinstance(table.get(parts[-1]), dict) and not isinstance(value, dict):
        raise ValueError(f"{key} is a table, not a value")
    table[parts[-1]] = value
    return data


def repeated_keys(settings):
    """The keys set more than once among ``settings``, sorted (each must be given once)."""
    keys = [s.key for s in settings]
    return sorted({k for k in keys if keys.count(k) > 1})


def members(settings):
    """Every combination of the settings' values, as a list of ``{key: value}`` (first slowest).

    Raises:
        ValueError: a key set twice.
    """
    keys = [s.key for s in settings]
    twice = repeated_keys(settings)
    if twice:
        raise ValueError(f"{', '.join(twice)} set more than once (give its values together: "
                         f"KEY=V1,V2)")
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(s.values for s in settings))]


def member_name(index, values, varied):
    """The folder of member ``index``: ``000_C_I=0.01_aspect_ratio=6`` (the varied keys)."""
    parts = [f"{key.rsplit('.', 1)[-1]}={_plain_value(values[key])}" for key in varied]
    name = "_".join([f"{index:03d}", *parts])
    name = re.sub(r"[^A-Za-z0-9._=+-]", "-", name)
    return name[:96]


def _plain_value(value):
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | dict):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def case_with(path, settings_values):
    """The case file at ``path`` with keys set (``{key: value}``), checked.

    Raises:
        CaseError: the file cannot be read, a key cannot be set, or the case is invalid.
    """
    data = cases.read_document(path)
    for key, value in settings_values.items():
        try:
            apply(data, key, value)
        except ValueError as err:
            raise cases.CaseError(path, f"--set {key}", "a key of a table", str(err)) from None
    return cases.parse_case(data, path)


# --- ensembles ------------------------------------------------------------------------------

def _flat(doc, keys):
    """Headline values of a summary as flat columns: name → (value, unit)."""
    units = doc.get("units", {})
    out = {}
    for key in keys:
        value, unit = doc.get(key), units.get(key, "")
        if value is None:
            continue
        if isinstance(value, bool):
            out[key] = (value, unit)
        elif isinstance(value, int | float):
            out[key] = (value, unit)
        elif isinstance(value, list) and 0 < len(value) <= 6 and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            for k, v in enumerate(value):
                out[f"{key}_{k + 1}"] = (v, unit)
        elif isinstance(value, dict):
            for sub, v in value.items():
                if isinstance(v, int | float) and not isinstance(v, bool):
                    out[f"{key}_{sub}"] = (v, unit)
    return out


def _header(name, unit):
    """``name [unit]`` as in every CSV of a run (``[-]`` dimensionless; fenicsvoid.output)."""
    return f"{name} [{unit if unit and unit != '-' else '-'}]"


def write_table(path, rows, varied):
    """``ensemble.csv``: member, the keys set, status, wall time, headline results (units)."""
    columns, units = [], {}
    for row in rows:
        for name, (_, unit) in row["results"].items():
            if name not in units:
                columns.append(name)
                units[name] = unit
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["member", *varied, "status", "wall_time [s]",
                         *(_header(c, units[c]) for c in columns)])
        for row in rows:
            values = [row["results"].get(c, (None, ""))[0] for c in columns]
            writer.writerow([row["name"], *(_plain_value(row["set"][k]) for k in varied),
                             row["status"],
                             "" if row["wall_time"] is None else f"{row['wall_time']:.6g}",
                             *("" if v is None else (f"{v:.12g}" if isinstance(v, float)
                                                     else str(v)) for v in values)])


def run_ensemble(path, fixed, grid, out, comm, *, force=False, quiet=False):
    """Run every member of a grid of settings on sub-communicators; one results folder.

    Args:
        path: the case file.
        fixed: ``{key: value}`` set in every member.
        grid: the members, ``{key: value}`` each (:func:`members`).
        out: the ensemble's results folder (the rules of :mod:`fenicsvoid.output`).
        comm: the communicator split among the members.
        force: replace an earlier results folder without a marker.
        quiet: no progress lines.

    Returns:
        ``(rows, failed)``: the table's rows (every rank) and the number of failed members.

    Raises:
        CaseError: a member's case is invalid (before any member runs, on every rank).
        DestinationError: ``out`` is refused (before any member runs, on every rank).
    """
    from fenicsvoid import cli, console, output, progress, scratch

    varied = [k for k in grid[0] if len({json.dumps(m[k]) for m in grid}) > 1] or list(grid[0])
    member_cases = cli._on_root(comm, lambda: [case_with(path, {**fixed, **m}) for m in grid],
                                os_error=lambda exc: cases.CaseError(
                                    path, "file", "a readable case file", str(exc)))
    scene = member_cases[0].scene
    names = [member_name(i, m, varied) for i, m in enumerate(grid)]
    ensemble_scratch = None

    def prepare():
        nonlocal ensemble_scratch
        dest = output.check_destination(out, case_file=path, force=force)
        scratch.remove_stale(dest)
        ensemble_scratch = scratch.Scratch(dest)
        (ensemble_scratch.path / "members").mkdir()
        return str(ensemble_scratch.path)

    def unwritable(exc):
        return output.DestinationError(out, "a destination whose parent can be written",
                                       f"{exc.filename}: {exc.strerror}")

    committed = False
    try:
        with scratch.uninterrupted():
            comm.barrier()
            base = Path(cli._on_root(comm, prepare, os_error=unwritable))
        n_groups = min(comm.size, len(grid))
        color = comm.rank * n_groups // comm.size
        group = comm.Split(color, comm.rank)
        if comm.rank == 0 and not quiet:
            print(f"fenicsvoid: ensemble of {len(grid)} {scene} runs ({', '.join(varied)}) on "
                  f"{n_groups} group(s) of ranks", flush=True)
        rows = []
        try:
            for i in range(color, len(grid), n_groups):
                start = time.perf_counter()
                row = {"name": names[i], "set": grid[i], "status": "ok", "results": {},
                       "wall_time": None}
                progress.log.info("member %d/%d %s …", i + 1, len(grid), names[i])
                try:
                    doc = cli.run_case(member_cases[i], base / "members" / names[i], group,
                                       quiet=True, settings={**fixed, **grid[i]})
                    row["results"] = _flat(doc, console.HEADLINES.get(scene, ()))
                    row["wall_time"] = doc["wall_time"]
                except RuntimeError as err:
                    row["status"] = f"failed: {err}"
                    row["wall_time"] = time.perf_counter() - start
                if group.rank == 0:
                    rows.append(row)
                    if not quiet:
                        print(f"fenicsvoid: member {i + 1}/{len(grid)} {names[i]}: "
                              f"{row['status']}, {row['wall_time']:.1f} s", flush=True)
        finally:
            group.Free()
        gathered = comm.gather(rows, root=0)

        def write():
            table = sorted((r for part in gathered for r in part), key=lambda r: r["name"])
            with output.ResultsFolder(out, scratch=base, scene="ensemble", case_file=path,
                                      force=force) as folder:
                for name in names:
                    if (base / "members" / name).is_dir():  # not for a failed member
                        (base / "members" / name).rename(folder.file(name))
                write_table(folder.file("ensemble.csv"), table, varied)
                folder.write_json("ensemble.json", {
                    "scene": scene, "case_file": str(path),
                    "set": {k: v for k, v in fixed.items()},
                    "varied": varied, "groups": n_groups,
                    "members": [{"name": r["name"], "set": r["set"], "status": r["status"],
                                 "wall_time": r["wall_time"],
                                 "summary": f"{r['name']}/summary.json"
                                 if r["status"] == "ok" else None,
                                 "results": {k: v for k, (v, _) in r["results"].items()}}
                                for r in table]})
            return table

        def failed_write(exc):
            return RuntimeError(f"writing the ensemble to {out} failed: {exc}")

        table = cli._on_root(comm, write, os_error=failed_write)
        committed = True
    finally:
        if ensemble_scratch is not None:
            with scratch.uninterrupted():
                ensemble_scratch.remove(success=committed)
    return table, sum(r["status"] != "ok" for r in table)
