"""Study parameters from TOML: every table maps onto a dataclass, every key must be given.

A TOML file is the complete record of a study, so nothing is filled in silently: a missing or
unknown key is a ValueError that names it (``materials.shell.shear_modulus``).
"""

from __future__ import annotations

from dolfinx_xfem.materials import ParameterError

import dataclasses
import pathlib
import tomllib
import types
import typing

__all__ = ["dataclass_from_table", "read_text", "read_toml", "to_toml", "toml_value"]


def read_text(path: str | pathlib.Path, what: str = "study file") -> str:
    """The text of a UTF-8 file; every error is a ValueError that names the file.

    Args:
        path: the file.
        what: what the file is, for messages.

    Raises:
        ValueError: if the file does not exist, is a folder, cannot be read, or is not UTF-8.
    """
    path = pathlib.Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError as err:
        raise ValueError(f"{what} {path} does not exist") from err
    except IsADirectoryError as err:
        raise ValueError(f"{what} {path} is a folder, not a file") from err
    except OSError as err:
        if path.is_dir():  # some systems say EACCES or EISDIR differently
            raise ValueError(f"{what} {path} is a folder, not a file") from err
        raise ValueError(f"{what} {path} cannot be read: {err.strerror or err}") from err
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise ValueError(f"{what} {path} is not UTF-8 text: byte {data[err.start]:#04x} on line "
                         f"{line} ({err.reason})") from err


def read_toml(path: str | pathlib.Path, what: str = "study file") -> dict:
    """Read a TOML file; errors (see :func:`read_text`, and invalid TOML) name the file."""
    path = pathlib.Path(path)
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{what} {path} is not valid TOML: {err}") from err


def dataclass_from_table(cls, table, where: str):
    """Build dataclass ``cls`` from a TOML table that gives exactly its fields.

    Args:
        cls: the dataclass.
        table: the parsed TOML table.
        where: dotted name of the table, for messages.

    Raises:
        ParameterError: on a missing table or key, an unknown key, a value of the wrong type, or
            a value the dataclass rejects.
    """
    if table is None:
        raise ParameterError(f"missing TOML table [{where}]")
    if not isinstance(table, dict):
        raise ParameterError(f"TOML key {where} must be a table, got {table!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    missing = [n for n in names if n not in table]
    if missing:
        raise ParameterError(f"missing TOML key(s) {', '.join(f'{where}.{n}' for n in missing)}")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ParameterError(f"unknown TOML key(s) {', '.join(f'{where}.{n}' for n in unknown)};"
                             f" [{where}] takes {', '.join(names)}")
    values = {}
    for name in names:
        values[name] = _coerce(table[name], hints[name], f"{where}.{name}")
    try:
        return cls(**values)
    except ValueError as err:
        raise ParameterError(f"[{where}] {err}") from err


def _coerce(value, hint, key: str):
    """Check a TOML value against a field's type (ints are accepted for floats)."""
    if typing.get_origin(hint) is list:
        (item,) = typing.get_args(hint)
        if not isinstance(value, list):
            raise ParameterError(f"TOML key {key} must be a list, got {value!r}")
        if dataclasses.is_dataclass(item):
            return [dataclass_from_table(item, v, f"{key}[{i}]") for i, v in enumerate(value)]
        return [_coerce(v, item, f"{key}[{i}]") for i, v in enumerate(value)]
    allowed = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    for kind in allowed:
        if kind is float and isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        if kind in (int, str, bool) and type(value) is kind:
            return value
    names = " or ".join(getattr(k, "__name__", str(k)) for k in allowed)
    raise ParameterError(f"TOML key {key} must be a {names}, got {value!r}")


def to_toml(sections: dict) -> str:
    """Write nested tables of dataclasses (or dicts of them) as TOML text."""
    lines: list[str] = []

    def emit(name: str, obj, header: str = "[{}]") -> None:
        if dataclasses.is_dataclass(obj):
            lines.append(header.format(name))
            tables = []
            for field in dataclasses.fields(obj):
                doc = _field_doc(type(obj), field.name)
                value = getattr(obj, field.name)
                if isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
                    tables.append((field.name, value, doc))  # arrays of tables come last
                    continue
                lines.append(f"{field.name} = {toml_value(value)}" + (f"  # {doc}" if doc
                                                                       else ""))
            lines.append("")
            for field_name, items, doc in tables:
                if doc:
                    lines.append(f"# {name}.{field_name}: {doc}")
                for item in items:
                    emit(f"{name}.{field_name}", item, "[[{}]]")
        else:
            for key, sub in obj.items():
                emit(f"{name}.{key}", sub)

    for name, obj in sections.items():
        emit(name, obj)
    return "\n".join(lines)


def toml_value(value) -> str:
    """A value in TOML (strings quoted, lists bracketed)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value)


def _field_doc(cls, name: str) -> str:
    """First line of the attribute docstring of a dataclass field (read from the source)."""
    import inspect

    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return ""
    lines = source.splitlines()
    for i, line in enumerate(lines[:-1]):
        if line.strip().startswith(f"{name}:"):
            nxt = lines[i + 1].strip()
            if nxt.startswith('"""'):
                return nxt.strip('"').strip().rstrip(".") if nxt.endswith('"""') else ""
    return ""
