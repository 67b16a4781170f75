"""Typed dataclasses built from plain dicts (YAML), with errors that name the bad field.

Config flows one way: YAML -> ``from_dict(cls, data)`` -> a frozen dataclass -> the constructor.
Unknown keys, wrong types and out-of-range numbers raise :class:`ConfigError` naming the key path and what is allowed.
A field's allowed range lives in its metadata: ``field(default=1.0, metadata={"range": (0.0, None)})``;
a ``Literal[...]`` annotation gives the allowed values.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

T = TypeVar("T")
SHORT = 80  # characters of a value that an error message shows


def short(value: Any, limit: int = SHORT) -> str:
    """``repr(value)`` cut to about ``limit`` characters, without building the whole repr first: a value a YAML
    alias bomb expanded (lists of lists sharing their items) would take gigabytes to repr in full."""
    import reprlib

    r = reprlib.Repr()
    r.maxlevel, r.maxstring, r.maxother, r.maxlong = 3, limit, limit, limit
    r.maxlist = r.maxtuple = r.maxdict = r.maxset = r.maxfrozenset = r.maxdeque = r.maxarray = 8
    text = r.repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


class ConfigError(ValueError):
    """A config value or key is not allowed; the message names the key path and the allowed keys or range."""


def _describe_range(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"


def _check_range(value: float, meta: dict, where: str) -> None:
    if "range" not in meta:
        return
    lo, hi = meta["range"]
    lo_open, hi_open = meta.get("open", (False, False))
    bad = (lo is not None and (value < lo or (lo_open and value == lo))) or (
        hi is not None and (value > hi or (hi_open and value == hi))
    )
    if bad or (isinstance(value, float) and math.isnan(value)):
        raise ConfigError(f"{where} = {short(value)} is out of range; allowed: {_describe_range(lo, hi, lo_open, hi_open)}")


def _convert(value: Any, tp: Any, where: str, meta: dict) -> Any:
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None:
            if type(None) in args:
                return None
            raise ConfigError(f"{where} may not be null")
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, where, meta)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError("; ".join(errors))
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ConfigError(f"{where} = {short(value)} is not allowed; allowed values: {', '.join(map(repr, allowed))}")
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where} must be a list, got {type(value).__name__} {short(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]", meta) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where} must have {len(args)} entries, got {len(value)}: {short(value)}")
        return tuple(_convert(v, a, f"{where}[{i}]", meta) for i, (v, a) in enumerate(zip(value, args)))
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a mapping of {tp.__name__} fields, got {short(value)}")
        return from_dict(tp, value, where)
    if tp is dict or origin is dict:  # a free mapping, validated by whoever consumes it (e.g. Scenario overrides)
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a mapping, got {short(value)}")
        if bad := [k for k in value if not isinstance(k, str)]:  # its keys become keyword arguments
            raise ConfigError(f"{where}: the key(s) {', '.join(map(short, bad))} are not field names")
        return dict(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {short(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(f"{where} must be an integer, got {short(value)}")
        _check_range(value, meta, where)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {short(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where} must be finite, got {short(value)}")
        _check_range(value, meta, where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {short(value)}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {where}")  # a bug in our dataclasses, not in the user's input


def _onto_default(f: dataclasses.Field, tp: Any, value: Any) -> Any:
    """A partial mapping for a nested dataclass field, merged onto that field's own default: ``camera: {pfa: 0.01}``
    changes the UAV camera's pfa and keeps its radius and pd, not the defaults of a bare SensorSpec."""
    if not (isinstance(value, dict) and dataclasses.is_dataclass(tp)):
        return value
    default = f.default if f.default is not dataclasses.MISSING else (
        f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
    return merge(to_dict(default), value) if dataclasses.is_dataclass(default) else value


def from_dict(cls: type[T], data: dict, where: str | None = None) -> T:
    """Build dataclass ``cls`` from ``data``; missing keys take their defaults, unknown keys are an error."""
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a mapping, got {type(data).__name__}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(map(short, unknown))} in {where}; allowed keys: {', '.join(fields)}")
    kwargs = {k: _convert(_onto_default(fields[k], hints[k], v), hints[k], f"{where}.{k}", dict(fields[k].metadata))
              for k, v in data.items()}
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        try:
            check()
        except ConfigError as err:  # its messages name the class; where says which file or key it came from
            if where == cls.__name__:
                raise
            raise ConfigError(f"{where}: {err}") from None
    return obj


def to_dict(obj: Any) -> Any:
    """Plain-YAML form of a config dataclass (tuples become lists)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


def merge(base: dict, override: dict) -> dict:
    """Recursive dict merge: ``override`` wins; nested mappings merge rather than replace."""
    out = dict(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


def parse_assignments(items: typing.Iterable[str], where: str = "--set") -> dict:
    """``["uav.speed_kmh=200", "reward.target=2"]`` -> nested dict; values parsed as YAML (flow) values."""
    import yaml

    out: dict = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{where} expects key=value, got {short(item)}")
        key, raw = item.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            raise ConfigError(f"{where} {short(item)}: the key must be dotted field names (e.g. policy.net_arch), "
                              f"got {short(key)}")
        allowed = "allowed: a YAML value such as 64, 0.5, true, [64, 64]"
        try:
            value = load_yaml_text(raw)
        except yaml.YAMLError as err:
            raise ConfigError(f"{where} {short(item)}: the value is not YAML ({_yaml_problem(err)}, column "
                              f"{_yaml_position(err, raw)[1]}); {allowed}") from None
        except YAMLLimitError as err:
            raise ConfigError(f"{where} {short(item)}: {err}; {allowed}, {err.allowed}") from None
        except RecursionError:
            raise ConfigError(f"{where} {short(item)}: the value nests too deeply to read; {allowed}, nested at "
                              f"most {MAX_YAML_DEPTH} deep") from None
        node = out
        for i, p in enumerate(parts[:-1]):
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{where} {short(item)}: {'.'.join(parts[:i + 1])} is set to a value elsewhere, so "
                                  "it has no fields to set")
        node[parts[-1]] = value
    return out


def _yaml_position(err: Exception, text: str) -> tuple[int, int]:
    """(line, column), 1-based, of a YAML error: from its mark, or (a reader error) from its character offset."""
    mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
    if mark is not None:
        return mark.line + 1, mark.column + 1
    pos = getattr(err, "position", None)
    if pos is None:
        return 1, 1
    before = text[:pos]
    return before.count("\n") + 1, pos - (before.rfind("\n") + 1) + 1


def _yaml_problem(err: Exception) -> str:
    problem = getattr(err, "problem", None)
    if problem:
        return str(problem)
    if getattr(err, "reason", None):  # yaml.reader.ReaderError: a character YAML does not allow
        return f"unacceptable character {getattr(err, 'character', '')!r}: {err.reason}"
    return str(err).splitlines()[0]


MAX_YAML_BYTES = 8 * 2**20  # a config is a few KB; a file this big is something else
# Values (scalars, lists and mappings) a YAML document may hold once its aliases are expanded: a 347-byte "billion
# laughs" (&a [x, x, ...], &b [*a, *a, ...], ...) loads as a small graph of shared lists, but whatever walks it (a
# conversion, a merge, an error message's repr) walks the expansion, 9^9 values and gigabytes
MAX_YAML_VALUES = 1_000_000
MAX_YAML_DEPTH = 64  # nesting of lists and mappings (a config nests 6 deep: Scenario.uuv.routes' waypoints)


class YAMLLimitError(ValueError):
    """A YAML document over :data:`MAX_YAML_VALUES` or :data:`MAX_YAML_DEPTH`, with a recursive alias, or with a key
    twice in one mapping: ``str(err)`` says what is wrong, ``allowed`` what would do, ``line`` (1-based) where."""

    def __init__(self, problem: str, allowed: str, line: int):
        super().__init__(problem)
        self.allowed, self.line = allowed, line


def _check_nodes(root) -> None:
    """:class:`YAMLLimitError` unless the composed document ``root`` is within the bounds, each mapping's keys
    distinct. The walk is over the node graph (an alias is the anchored node itself, met again), each node once: its
    expanded size and depth are memoized, so the check costs what the file holds, not what it expands to."""
    import yaml

    merge_tag = "tag:yaml.org,2002:merge"
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    open_: set[int] = set()  # nodes whose children are being walked: meeting one again is a cycle
    stack = [(root, False)]
    while stack:
        node, closing = stack.pop()
        key = id(node)
        if isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        if closing:
            open_.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            if size[key] > MAX_YAML_VALUES:
                raise YAMLLimitError(f"it holds more than {MAX_YAML_VALUES:,} values once its aliases (*name) are "
                                     "expanded", f"at most {MAX_YAML_VALUES:,} values, aliases expanded",
                                     node.start_mark.line + 1)
            if depth[key] > MAX_YAML_DEPTH:
                raise YAMLLimitError(f"its lists and mappings nest more than {MAX_YAML_DEPTH} deep",
                                     f"nested at most {MAX_YAML_DEPTH} deep", node.start_mark.line + 1)
            continue
        if key in size:
            continue
        if key in open_:
            raise YAMLLimitError("an alias (*name) inside the value it names (a recursive alias)",
                                 "aliases of values complete before them", node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            first_line: dict[tuple, int] = {}  # PyYAML keeps the last of a key given twice, without a word
            for k, _ in node.value:
                if isinstance(k, yaml.ScalarNode) and k.tag != merge_tag:
                    line = k.start_mark.line + 1
                    if (k.tag, k.value) in first_line:
                        raise YAMLLimitError(f"the key {short(k.value)} appears twice in one mapping (first on line "
                                             f"{first_line[k.tag, k.value]})", "each key once in a mapping", line)
                    first_line[k.tag, k.value] = line
        open_.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in size)


@functools.lru_cache(maxsize=1)
def _bounded_loader():
    """PyYAML's SafeLoader that refuses what :func:`_check_nodes` refuses, before anything is built from it."""
    import yaml

    class BoundedSafeLoader(yaml.SafeLoader):
        def compose_document(self):
            node = super().compose_document()
            if node is not None:
                _check_nodes(node)
            return node

    return BoundedSafeLoader


def load_yaml_text(text: str):
    """``yaml.safe_load(text)`` within the bounds (:class:`YAMLLimitError`): every user's YAML, files and ``--set``
    values, is read through here. RecursionError for a document nested past what PyYAML's composer can recurse."""
    import yaml

    return yaml.load(text, Loader=_bounded_loader())  # a SafeLoader's subclass


def read_yaml(path: str | Path, what: str) -> dict:
    """The mapping in YAML file ``path``; a file that cannot be read, is not YAML or not a mapping raises
    :class:`ConfigError` naming the file (``FILE:LINE:COLUMN`` for a syntax error) and ``what`` it should hold.

    An empty file is an empty mapping. Every loader of a user's YAML goes through here, so that a broken file is
    one clear error, never a traceback from yaml.

    :param what: what the file holds, for the message, e.g. "a scenario (a mapping of Scenario fields)"
    """
    import yaml

    try:
        if not Path(path).is_file():  # a folder, or a device or pipe that reading would never finish (/dev/zero)
            raise ConfigError(f"{path}: not a regular file; allowed: a YAML file holding {what}")
        if (size := Path(path).stat().st_size) > MAX_YAML_BYTES:
            raise ConfigError(f"{path}: {size} bytes; allowed: a YAML file of at most {MAX_YAML_BYTES} bytes holding "
                              f"{what}")
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not a text file (byte {err.start} is not UTF-8); allowed: {what} in YAML") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot be read ({err.strerror or err}); allowed: a readable YAML file holding "
                          f"{what}") from None
    try:
        data = load_yaml_text(text)
    except yaml.YAMLError as err:
        line, column = _yaml_position(err, text)
        raise ConfigError(f"{path}:{line}:{column}: not valid YAML ({_yaml_problem(err)}); allowed: {what}") from None
    except YAMLLimitError as err:
        raise ConfigError(f"{path}:{err.line}: {err}; allowed: {what}, {err.allowed}") from None
    except RecursionError:
        raise ConfigError(f"{path}: nested too deeply to read; allowed: {what}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: holds a {type(data).__name__}, not a mapping; allowed: {what}")
    if bad := [k for k in data if not isinstance(k, str)]:
        raise ConfigError(f"{path}: the key(s) {', '.join(map(short, bad))} are not names; allowed: {what}")
    return data
