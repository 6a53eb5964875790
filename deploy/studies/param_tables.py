"""The parameter tables' machinery (issue 18): every parameter's meaning and source lives next to its
definition, one table per wing: the fetch/build persona's in ``agents.fetchbuild.persona.PARAMETERS``, the
kitting persona's in ``agents.kitting.parameters``, the planners' in ``planner.kitting.parameters`` and
``planner.fetchbuild.parameters``, the fetch/build study file's in ``deploy.studies.fetchbuild.PARAMETERS``. Each
maps a class (or a module, for its constants) to {field: (meaning, source, where)}; ``check`` (and the test)
finds a field without an entry, an entry without a field, and a source that is not one of ``SOURCES``.
``section`` makes one table of values; each study kind's ``parameters`` hook puts its sections together."""
from __future__ import annotations

import dataclasses
import importlib
from typing import Any

import msgspec

# the paper (000-004, with its section), a named model from the literature (cited), a measurement of ours,
# or our choice
SOURCES = ("paper", "literature", "measured", "choice")
TABLES = ("agents.fetchbuild.persona", "agents.kitting.parameters", "planner.kitting.parameters",
          "planner.fetchbuild.parameters", "deploy.studies.fetchbuild")


def tables() -> dict[str, dict[str, tuple[str, str, str]]]:
    """Every table: class or module path -> {field: (meaning, source, where)}."""
    out: dict[str, dict[str, tuple[str, str, str]]] = {}
    for mod in TABLES:
        table = importlib.import_module(mod).PARAMETERS
        if mod == "agents.fetchbuild.persona":
            table = {"agents.fetchbuild.persona.FetchBuildPersona": table}
        elif mod == "deploy.studies.fetchbuild":
            table = {"deploy.studies.fetchbuild.StudyFile": table}
        out.update(table)
    return out


def resolve(path: str) -> Any:
    """``pkg.module.Class`` or ``pkg.module``."""
    try:
        return importlib.import_module(path)
    except ImportError:
        mod, _, name = path.rpartition(".")
        return getattr(importlib.import_module(mod), name)


def fields(obj: Any) -> dict[str, Any]:
    """A class's fields with their defaults (msgspec Struct or dataclass), or a module's upper-case constants
    named in its table."""
    if isinstance(obj, type) and issubclass(obj, msgspec.Struct):
        out = {}
        for f in msgspec.structs.fields(obj):
            if f.default is not msgspec.NODEFAULT:
                out[f.name] = f.default
            elif f.default_factory is not msgspec.NODEFAULT:
                out[f.name] = f.default_factory()
            else:
                out[f.name] = None
        return out
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            if f.default is not dataclasses.MISSING:
                out[f.name] = f.default
            elif f.default_factory is not dataclasses.MISSING:
                out[f.name] = f.default_factory()
            else:
                out[f.name] = None
        return out
    raise TypeError(f"{obj!r} is neither a msgspec Struct nor a dataclass")


def check() -> list[str]:
    """What is wrong with the tables: a field without an entry, an entry without a field, a bad source."""
    problems = []
    for path, table in tables().items():
        try:
            obj = resolve(path)
        except (ImportError, AttributeError) as e:
            problems.append(f"{path}: cannot be imported ({e})")
            continue
        if isinstance(obj, type):
            have = set(fields(obj))
            for f in sorted(have - set(table)):
                problems.append(f"{path}.{f}: no entry (what it means and where it comes from)")
            for f in sorted(set(table) - have):
                problems.append(f"{path}.{f}: an entry for a field that does not exist")
        else:
            for f in sorted(table):
                if not hasattr(obj, f):
                    problems.append(f"{path}.{f}: an entry for a constant that does not exist")
        for f, entry in table.items():
            if len(entry) != 3 or not all(isinstance(x, str) and x for x in entry):
                problems.append(f"{path}.{f}: an entry is (meaning, source, where), three non-empty strings")
            elif entry[1] not in SOURCES:
                problems.append(f"{path}.{f}: source {entry[1]!r} is not one of {', '.join(SOURCES)}")
    return problems


# --- a study's parameters --------------------------------------------------------------------------------
def plain(v: Any) -> Any:
    """A JSON value: dataclasses and Structs as objects, tuples as lists, numpy arrays as lists."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if hasattr(v, "tolist"):  # numpy
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): plain(x) for k, x in v.items()}
    return msgspec.to_builtins(v, str_keys=True)


def section(title: str, path: str, values: dict[str, Any] | None = None,
             presets: dict[str, dict[str, Any]] | None = None, note: str = "") -> dict:
    """One table: every entry of ``path`` with its value (``values``) or its value per preset (``presets``)."""
    table = tables()[path]
    obj = resolve(path)
    defaults = fields(obj) if isinstance(obj, type) else {f: getattr(obj, f) for f in table}
    rows = []
    for name, (meaning, source, where) in table.items():
        row: dict[str, Any] = {"parameter": name}
        if presets is not None:
            row["values"] = {p: plain(v.get(name)) for p, v in presets.items()}
        else:
            row["value"] = plain((values or {}).get(name, defaults.get(name)))
        rows.append({**row, "meaning": meaning, "source": source, "where": where})
    return {"section": title, "of": path, "note": note, "rows": rows}


def team_of(raw: dict, default: str):
    from deploy.team.paths import data_path
    from deploy.team.teamfile import load_team

    path = data_path(raw.get("team", default))
    return path, load_team(path)


def planner_params(team, kind: str) -> tuple[str, dict[str, Any]]:
    from deploy.team.resolve import member_params

    peer = next((p for p in team.peers if p.kind == kind), None)
    if peer is None:
        return "", {}
    return peer.name, member_params(kind, peer.name, dict(peer.params), dict(team.scenario_params))
