"""Typed configuration: YAML (or JSON) into dataclasses, every error naming the file and the key path.

Same contract as drake's `yaml_load_typed` (unknown keys and wrong types are errors, missing keys take the
dataclass default) but its messages name the key path (`sensors.camera.focal`), which is what a user with a
broken scenario needs. PyYAML's safe loader builds plain data only: nothing in a file is executed.
"""
from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path

import yaml


class ConfigError(Exception):
    """A problem with a configuration file; str() is one line: 'FILE: key.path: what is wrong'."""

    def __init__(self, file, key: str, problem: str):
        self.file, self.key, self.problem = str(file), key, problem
        super().__init__(f"{self.file}: {key}: {problem}" if key else f"{self.file}: {problem}")

    @property
    def problems(self) -> list["ConfigError"]:
        return [self]


class ConfigErrors(ConfigError):
    """Every problem found in one pass; str() is still one line (the first, and how many more there are),
    `problems` has them all (what `twin check` prints)."""

    def __init__(self, problems: list[ConfigError]):
        self.all = [p for e in problems for p in e.problems]
        first, more = self.all[0], len(self.all) - 1
        tail = f" (and {more} more problem{'s' * (more > 1)}: `twin check` lists them all)" if more else ""
        super().__init__(first.file, first.key, first.problem + tail)

    @property
    def problems(self) -> list[ConfigError]:
        return self.all


class Checks:
    """`need(ok, key, problem)` for validators: collects a ConfigError for each check that fails (starting from
    `earlier` ones, e.g. the loader's) and returns ok, so that a check that depends on another can be skipped;
    `found` is what was found."""

    def __init__(self, file, earlier=()):
        self.file, self.found = file, list(earlier)
        # a value that did not load keeps its default: a check of its section would report that default, so the
        # section's checks are skipped (`fleet[0].count: two` does not also say fleet[0].starts needs 1 start)
        self.unsound = {e.key.rsplit(".", 1)[0] for e in self.found if not e.problem.startswith("unknown key")}

    def __call__(self, ok: bool, key: str, problem: str) -> bool:
        if not ok and not any(key == u or key.startswith((u + ".", u + "[")) for u in self.unsound):
            self.found.append(ConfigError(self.file, key, problem))
        return ok


def infinite_values(obj, key: str = ""):
    """(key, value) of every infinite float in a loaded dataclass tree: NaN never loads, and where a finite
    number is meant an infinite one is an error too (the caller says where infinity means something)."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            yield from infinite_values(getattr(obj, f.name), f"{key}.{f.name}" if key else f.name)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from infinite_values(v, f"{key}[{i}]")
    elif isinstance(obj, float) and math.isinf(obj):
        yield key, obj


def raise_problems(problems: list[ConfigError]) -> None:
    """Raise what a pass collected: nothing, the one ConfigError, or ConfigErrors."""
    if len(problems) == 1:
        raise problems[0]
    if problems:
        raise ConfigErrors(problems)


def read_yaml(path) -> object:
    """Parse a YAML/JSON file into plain data; syntax errors become a ConfigError with line and column."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(path, "", "no such file") from None
    except OSError as e:
        raise ConfigError(path, "", f"cannot read: {e.strerror}") from None
    return parse_yaml(text, path)


def parse_yaml(text: str, source) -> object:
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise ConfigError(source, "", f"YAML syntax error at {where}: {e.problem}") from None
    except yaml.YAMLError as e:
        raise ConfigError(source, "", f"YAML error: {e}") from None


def merge(base, override):
    """Deep-merge mappings (override wins), for `--scenario-text` on top of a file."""
    if isinstance(base, dict) and isinstance(override, dict):
        out = dict(base)
        for k, v in override.items():
            out[k] = merge(base.get(k), v) if k in base else v
        return out
    return override


def _type_name(t) -> str:
    return getattr(t, "__name__", str(t))


def load_typed(cls, data, *, file, key: str = "", problems: list | None = None):
    """Build `cls` (a dataclass, list[...], float, int, str, bool or Optional) from plain data. With a
    `problems` list, a dataclass's bad or unknown keys are collected there (a bad key keeps its default) and
    loading goes on, so that one pass finds every problem; otherwise the first raises ConfigError."""
    origin = typing.get_origin(cls)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(cls)
        if data is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return load_typed(a, data, file=file, key=key)
            except ConfigError as e:
                errors.append(e.problem)
        raise ConfigError(file, key, "; ".join(errors))
    if origin is list:
        (item,) = typing.get_args(cls)
        if not isinstance(data, list):
            raise ConfigError(file, key, f"expected a list, got {_describe(data)}")
        return [load_typed(item, v, file=file, key=f"{key}[{i}]", problems=problems) for i, v in enumerate(data)]
    if origin is dict:
        kt, vt = typing.get_args(cls)
        if not isinstance(data, dict):
            raise ConfigError(file, key, f"expected a mapping, got {_describe(data)}")
        return {load_typed(kt, k, file=file, key=key): load_typed(vt, v, file=file, key=f"{key}.{k}", problems=problems)
                for k, v in data.items()}
    if dataclasses.is_dataclass(cls):
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(file, key, f"expected a mapping for {cls.__name__}, got {_describe(data)}")
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
        unknown = [ConfigError(file, f"{key}.{k}" if key else str(k), f"unknown key (known: {', '.join(fields)})")
                   for k in data if k not in fields]
        if unknown and problems is None:
            raise unknown[0]
        if unknown:
            problems.extend(unknown)
        kwargs = {}
        for name, f in fields.items():
            sub = f"{key}.{name}" if key else name
            if name in data:
                before = len(problems) if problems is not None else 0
                try:
                    kwargs[name] = load_typed(hints[name], data[name], file=file, key=sub, problems=problems)
                except ConfigError as e:
                    if problems is None or (f.default is dataclasses.MISSING
                                            and f.default_factory is dataclasses.MISSING):
                        raise
                    problems.append(e)  # the key keeps its default; loading goes on
                    continue
                if dataclasses.is_dataclass(hints[name]) and f.default_factory is not dataclasses.MISSING:
                    # a section overrides the keys it gives: the others keep the enclosing default's values
                    # (a 3D scenario's `optimiser:` keeps the 3D defaults, not the 2D ones of OptimiserSpec())
                    failed = {e.key for e in problems[before:]} if problems is not None else set()
                    inner = {g.name for g in dataclasses.fields(hints[name])}
                    given = [k for k in (data[name] or {}) if k in inner and f"{sub}.{k}" not in failed]
                    base = f.default_factory()
                    kwargs[name] = dataclasses.replace(base, **{k: getattr(kwargs[name], k) for k in given})
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(file, sub, "missing required key")
        return cls(**kwargs)
    if cls is float:
        if isinstance(data, bool):
            raise ConfigError(file, key, f"expected a number, got {_describe(data)}")
        if isinstance(data, (int, float)) and not (isinstance(data, float) and math.isnan(data)):
            return float(data)
        value = _as_float(data) if isinstance(data, str) else None  # PyYAML reads 3.0e5 as a string
        if value is not None:
            return value
        raise ConfigError(file, key, f"expected a number, got {_describe(data)}")
    if cls is int:
        if isinstance(data, int) and not isinstance(data, bool):
            return data
        raise ConfigError(file, key, f"expected an integer, got {_describe(data)}")
    if cls is bool:
        if isinstance(data, bool):
            return data
        raise ConfigError(file, key, f"expected true or false, got {_describe(data)}")
    if cls is str:
        if isinstance(data, str):
            return data
        raise ConfigError(file, key, f"expected a string, got {_describe(data)}")
    raise TypeError(f"unsupported config type {_type_name(cls)}")


def _as_float(text: str) -> float | None:
    """A number written as text ('3.0e5', 'inf'), or None; NaN is not a number a scenario may give."""
    try:
        value = float(text)
    except ValueError:
        return None
    return None if math.isnan(value) else value


def _describe(data) -> str:
    if isinstance(data, (dict, list)):
        return type(data).__name__.replace("dict", "a mapping").replace("list", "a list")
    return f"{data!r}"
