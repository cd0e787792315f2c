"""One validated reading of every input file: the limits, the parsers and the typed checks.

:func:`read_text` (size, UTF-8), :func:`load_yaml` and :func:`load_json` (strict parsers),
:func:`check_tree` (depth, sizes, text and numbers of a parsed document) and :class:`Reader`
(typed accessors that raise the format's :class:`~mhandling.errors.InputError` as
``FILE: ENTRY: PROBLEM``). The limits are the ``MAX_*`` constants. See docs/formats.md#limits.
"""

from __future__ import annotations

import gc
import json
import math
from collections.abc import Hashable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

import yaml
from yaml.constructor import ConstructorError

from mhandling.errors import InputError, excerpt

# --------------------------------------------------------------------------- limits

#: largest domain or plan JSON file [bytes]: 10 MiB
MAX_FILE_BYTES = 10 * 1024 * 1024
#: largest scenario YAML file [bytes]: 2 MiB, some 13,000 objects (YAML, even through libyaml,
#: reads about a megabyte a second: a larger factory is better given as a domain JSON)
MAX_SCENARIO_BYTES = 2 * 1024 * 1024
#: largest configuration database [bytes]: 100 MiB (a compiled scenario is larger than it)
MAX_DB_BYTES = 100 * 1024 * 1024
#: deepest nesting of lists and mappings in a document (the bundled scenarios have 6)
MAX_DEPTH = 32
#: most entries of one list or mapping
MAX_ITEMS = 100_000
#: most values in one document, YAML aliases expanded (each use counts its whole value)
MAX_VALUES = 2_000_000
#: most uses of YAML aliases (``*name``) in one scenario
MAX_ALIASES = 100
#: longest name of an end-effector, workspace, object, object type, grasp, face or model
MAX_NAME = 200
#: longest text (a description, a skip reason) [characters]
MAX_TEXT = 100_000
#: largest magnitude of any number in any input file
MAX_NUMBER = 1e15
#: most digits of an integer that the parsers convert at all (more: refused unread)
MAX_DIGITS = 20
#: longest duration, release time or travel time, given or derived [s]
MAX_TIME = 1e9
#: largest magnitude of a coordinate, a length or a speed [m, m/s]
MAX_COORD = 1e6
#: largest capacity of an end-effector [objects]
MAX_CAPACITY = 1_000_000
#: most reach cuboids of all end-effectors when workspaces are derived from them (the
#: derivation cuts space into cells along every cuboid face: cubic in this number)
MAX_DERIVE_CUBOIDS = 16


def known(names: Iterable[str], *, sort: bool = False, limit: int = 12) -> str:
    """``known: a, b, c`` for a message: at most ``limit`` names, each cut short."""
    shown = sorted(names) if sort else list(names)
    if not shown:
        return "none are defined"
    cut = [n if len(n) <= 40 else n[:39] + "…" for n in shown[:limit]]
    return "known: " + ", ".join(cut) + (", ..." if len(shown) > limit else "")


# --------------------------------------------------------------------------- files


def read_text(path: str | Path, error: type[InputError], limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a file that must not be empty nor larger than ``limit`` bytes; every
    defect becomes ``error(path, "", ...)``. The size is checked before reading, and no more
    than ``limit`` bytes are ever read (a device file that never ends is refused too)."""
    source = str(path)
    try:
        size = Path(path).stat().st_size
        if size > limit:
            _too_big(error, source, f"file of {size} bytes", limit)
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(source, "", f"cannot read file ({exc.strerror})") from None
    if len(data) > limit:
        _too_big(error, source, f"more than {limit} bytes", limit)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise error(source, "", "not a text file (UTF-8)") from None
    if not text.strip():
        raise error(source, "", "empty file")
    return text


def _too_big(error: type[InputError], source: str, size: str, limit: int) -> NoReturn:
    mib = f"{limit // (1024 * 1024)} MiB"
    raise error(source, "", f"{size}, larger than the limit of {mib} for this kind of file")


class Refused:
    """A value that a parser would not convert (an integer of thousands of digits, ``NaN``):
    it stays in the document in its place so that :func:`check_tree` reports it with its
    entry."""

    __slots__ = ("problem",)

    def __init__(self, problem: str) -> None:
        self.problem = problem

    def __repr__(self) -> str:
        return "<refused>"


def _integer(text: str) -> int | Refused:
    digits = len(text.lstrip("+-"))
    return _long(digits) if digits > MAX_DIGITS else int(text)


def _long(digits: int) -> Refused:
    return Refused(f"an integer of {digits} digits, beyond the limit of {MAX_NUMBER:g} in size")


# --------------------------------------------------------------------------- YAML

_YAMLBase: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _LoadProblem(yaml.MarkedYAMLError):
    """A YAML document that parses but that mhandling refuses (not "malformed")."""


class _Loader(_YAMLBase):  # type: ignore[valid-type,misc]
    """Safe loading (the C loader when PyYAML has it) that refuses repeated keys, more than
    :data:`MAX_ALIASES` alias uses and integers of more than :data:`MAX_DIGITS` digits."""

    aliases = 0

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        if node in self.constructed_objects:
            self.aliases += 1
            if self.aliases > MAX_ALIASES:
                raise _LoadProblem(
                    problem=f"more than {MAX_ALIASES} uses of aliases (*name) in all, "
                    "the last of this anchored value",
                    problem_mark=node.start_mark,
                )
        return super().construct_object(node, deep=deep)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if not isinstance(node, yaml.MappingNode):
            raise ConstructorError(
                None, None, f"expected a mapping node, but found {type(node).__name__}", None
            )
        own = [k for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge"]
        self.flatten_mapping(node)  # merge keys (<<): their entries come first, own ones win
        merged = len(node.value) - len(own)
        mapping: dict[Any, Any] = {}
        first: dict[Any, yaml.Node] = {}
        for i, (key_node, value_node) in enumerate(node.value):
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, Hashable):
                raise ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    "found unhashable key",
                    key_node.start_mark,
                )
            if i >= merged:
                if key in first:
                    raise _LoadProblem(
                        problem=f"duplicate key {excerpt(key)} "
                        f"(first at line {first[key].start_mark.line + 1})",
                        problem_mark=key_node.start_mark,
                    )
                first[key] = key_node
            mapping[key] = self.construct_object(value_node, deep=deep)
        return mapping

    def construct_yaml_int(self, node: yaml.Node) -> int | Refused:
        digits = str(self.construct_scalar(node)).lstrip("+-").replace("_", "")
        if len(digits) > MAX_DIGITS:
            return _long(len(digits))
        return int(super().construct_yaml_int(node))


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)


def parse_yaml(text: str, source: str, error: type[InputError]) -> Any:
    """Parse YAML text (one document) with the checks of :class:`_Loader`."""
    loader = _Loader(text)
    collecting = gc.isenabled()
    gc.disable()  # the parse makes millions of objects and no cycles: collections only cost
    try:
        return loader.get_single_data()
    except _LoadProblem as exc:
        raise error(source, _where(exc.problem_mark), str(exc.problem)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise error(source, _where(mark), f"malformed YAML: {problem}") from None
    except RecursionError:
        raise error(source, "", f"nested deeper than {MAX_DEPTH} levels") from None
    finally:
        if collecting:
            gc.enable()
        loader.dispose()


def load_yaml(path: str | Path, error: type[InputError]) -> Any:
    """Read and parse a YAML file of at most :data:`MAX_SCENARIO_BYTES` (:func:`read_text`,
    then :func:`parse_yaml`)."""
    return parse_yaml(read_text(path, error, MAX_SCENARIO_BYTES), str(path), error)


def _where(mark: Any) -> str:
    if mark is None:
        return ""
    return f"line {mark.line + 1} column {mark.column + 1}"


# --------------------------------------------------------------------------- JSON


def _constant(name: str) -> Refused:
    return Refused(f"{name} is not a number (strict JSON has no NaN or Infinity)")


def parse_json(text: str, source: str, error: type[InputError]) -> Any:
    """Parse JSON text; ``NaN``, ``Infinity`` and integers of more than :data:`MAX_DIGITS`
    digits are left as :class:`Refused` for :func:`check_tree` to report in place."""
    try:
        return json.loads(text, parse_constant=_constant, parse_int=_integer)
    except json.JSONDecodeError as exc:
        raise error(
            source, f"line {exc.lineno} column {exc.colno}", f"malformed JSON: {exc.msg}"
        ) from None
    except RecursionError:
        raise error(source, _too_deep(text), f"nested deeper than {MAX_DEPTH} levels") from None


def _too_deep(text: str) -> str:
    """``line L column C`` where JSON text first nests deeper than :data:`MAX_DEPTH` (only
    called once the parser gave up: it walks the text in Python)."""
    depth, line, start, in_string, escaped = 0, 1, 0, False, False
    for i, c in enumerate(text):
        if in_string:
            if escaped:
                escaped = False
            elif c == "\\":
                escaped = True
            elif c == '"':
                in_string = False
        elif c == '"':
            in_string = True
        elif c in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                return f"line {line} column {i - start + 1}"
        elif c in "]}":
            depth -= 1
        elif c == "\n":
            line, start = line + 1, i + 1
    return ""


def load_json(path: str | Path, error: type[InputError]) -> Any:
    """Read and parse a JSON file (:func:`read_text`, then :func:`parse_json`)."""
    return parse_json(read_text(path, error), str(path), error)


# --------------------------------------------------------------------------- the tree


class _TreeProblem(Exception):
    def __init__(self, problem: str) -> None:
        self.problem = problem
        self.path: list[Any] = []


def _entry(path: Sequence[Any]) -> str:
    out = ""
    for p in path:
        if isinstance(p, int) and not isinstance(p, bool):
            out += f"[{p}]"
        else:
            text = p if isinstance(p, str) else excerpt(p)
            out += f".{text}" if out else text
    return out or "top level"


def check_tree(data: Any, source: str, error: type[InputError]) -> None:
    """Raise ``error(source, ENTRY, PROBLEM)`` unless the parsed document ``data`` keeps the
    limits: at most :data:`MAX_DEPTH` levels, :data:`MAX_ITEMS` entries in a list or mapping,
    :data:`MAX_VALUES` values in all (YAML aliases expanded), text of at most :data:`MAX_TEXT`
    characters without lone surrogates, finite numbers of magnitude at most
    :data:`MAX_NUMBER`, and nothing but mappings, lists, text, numbers, booleans and null (no
    dates, sets or binary)."""
    budget = [MAX_VALUES]
    try:
        _walk(data, 0, budget)
    except _TreeProblem as exc:
        raise error(source, _entry(exc.path[::-1]), exc.problem) from None


def _walk(v: Any, depth: int, budget: list[int]) -> None:
    budget[0] -= 1
    if budget[0] < 0:
        raise _TreeProblem(
            f"more than {MAX_VALUES} values in the document (YAML aliases count at every use)"
        )
    if isinstance(v, str):
        _check_text(v)
    elif v is None or isinstance(v, bool):
        return
    elif isinstance(v, int):
        if abs(v) > MAX_NUMBER:
            raise _TreeProblem(f"number {excerpt(v)} beyond the limit of {MAX_NUMBER:g} in size")
    elif isinstance(v, float):
        if not math.isfinite(v):
            raise _TreeProblem(
                f"expected a finite number, got {excerpt(v)} (at most {MAX_NUMBER:g} in size)"
            )
        if abs(v) > MAX_NUMBER:
            raise _TreeProblem(f"number {v:g} beyond the limit of {MAX_NUMBER:g} in size")
    elif isinstance(v, list | dict):
        if depth >= MAX_DEPTH:
            raise _TreeProblem(f"nested deeper than {MAX_DEPTH} levels")
        if len(v) > MAX_ITEMS:
            raise _TreeProblem(f"{len(v)} entries, more than the limit of {MAX_ITEMS}")
        if isinstance(v, list):
            for i, x in enumerate(v):
                try:
                    _walk(x, depth + 1, budget)
                except _TreeProblem as exc:
                    exc.path.append(i)
                    raise
        else:
            for k, x in v.items():
                try:
                    if isinstance(k, str):
                        _check_text(k)
                    elif isinstance(k, Refused):
                        raise _TreeProblem(k.problem)
                    elif not (k is None or isinstance(k, int | float)):
                        raise _TreeProblem(f"a key of type {type(k).__name__}: {excerpt(k)}")
                    _walk(x, depth + 1, budget)
                except _TreeProblem as exc:
                    exc.path.append(k)
                    raise
    elif isinstance(v, Refused):
        raise _TreeProblem(v.problem)
    else:
        raise _TreeProblem(
            f"unsupported value of type {type(v).__name__} (expected a mapping, a list, text, "
            f"a number, true/false or null): {excerpt(v)}"
        )


def _check_text(s: str) -> None:
    if len(s) > MAX_TEXT:
        raise _TreeProblem(f"text of {len(s)} characters, longer than the limit of {MAX_TEXT}")
    if not s.isascii():
        try:
            s.encode("utf-8")
        except UnicodeEncodeError:
            raise _TreeProblem(f"text with a lone surrogate character: {excerpt(s)}") from None


# --------------------------------------------------------------------------- typed reads


class Reader:
    """Typed accessors over a checked document, raising ``error(source, entry, problem)``.

    ``mapping_word`` is what a mapping is called in the messages: ``mapping`` (YAML) or
    ``object`` (JSON).
    """

    def __init__(self, source: str, error: type[InputError], mapping_word: str = "mapping") -> None:
        self.source = source
        self.error = error
        self.mapping_word = mapping_word

    def fail(self, entry: str, problem: str) -> InputError:
        return self.error(self.source, entry or "top level", problem)

    def mapping(self, v: Any, entry: str, keys: Sequence[str] | None = None) -> dict[Any, Any]:
        if not isinstance(v, dict):
            article = "an" if self.mapping_word[0] in "aeiou" else "a"
            raise self.fail(entry, f"expected {article} {self.mapping_word}, got {kind(v)}")
        if keys is not None:
            for k in v:
                if k not in keys:
                    raise self.fail(entry, f"unknown key {excerpt(k)} (known: {', '.join(keys)})")
        return v

    def named_mapping(self, v: Any, entry: str) -> dict[str, Any]:
        """A mapping whose keys are names (object types, grasps, ...)."""
        m = self.mapping(v, entry)
        for k in m:
            self.name(k, entry, what="a name as key")
        return m

    def seq(self, v: Any, entry: str) -> list[Any]:
        if not isinstance(v, list):
            raise self.fail(entry, f"expected a list, got {kind(v)}")
        return v

    def need(self, m: Mapping[str, Any], key: str, entry: str) -> Any:
        """``m[key]``, which must be given and not null."""
        if key not in m or m[key] is None:
            raise self.fail(entry, f"missing {key!r}")
        return m[key]

    def require(self, m: Mapping[str, Any], key: str, entry: str) -> Any:
        """``m[key]``, which must be given (null is checked by the value's own check)."""
        if key not in m:
            raise self.fail(entry, f"missing {key!r}")
        return m[key]

    def name(self, v: Any, entry: str, what: str = "a name") -> str:
        """A name: non-blank printable text (no control character) of at most
        :data:`MAX_NAME` characters."""
        if not isinstance(v, str) or not v.strip():
            raise self.fail(entry, f"expected {what}, got {excerpt(v)}")
        if len(v) > MAX_NAME:
            raise self.fail(
                entry, f"a name of {len(v)} characters, longer than the limit of {MAX_NAME}"
            )
        if not v.isprintable():
            raise self.fail(
                entry, f"a name must be printable (no control characters): {excerpt(v)}"
            )
        return v

    def optional_name(self, v: Any, entry: str) -> str | None:
        return None if v is None else self.name(v, entry)

    def text(self, v: Any, entry: str) -> str:
        """Free text (a description); :func:`check_tree` has bounded its length."""
        if not isinstance(v, str):
            raise self.fail(entry, f"expected text, got {excerpt(v)}")
        return v

    def flag(self, v: Any, entry: str) -> bool:
        if not isinstance(v, bool):
            raise self.fail(entry, f"expected true or false, got {excerpt(v)}")
        return v

    def number(
        self,
        v: Any,
        entry: str,
        *,
        minimum: float | None = 0.0,
        positive: bool = False,
        maximum: float = MAX_TIME,
    ) -> float:
        """A finite number in ``[minimum, maximum]`` (``[-maximum, maximum]`` without a
        minimum), above 0 when ``positive``."""
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(entry, f"expected a number, got {excerpt(v)}")
        if positive and v <= 0:
            raise self.fail(entry, f"must be positive, got {v}")
        if minimum is not None and v < minimum:
            raise self.fail(entry, f"must not be negative, got {v}")
        if abs(v) > maximum:
            raise self.fail(entry, f"must be at most {maximum:g} in size, got {v:g}")
        return float(v)

    def integer(self, v: Any, entry: str, *, minimum: int, maximum: int, what: str = "") -> int:
        """An integer in ``[minimum, maximum]``; ``what`` names it in the problem (``capacity
        must be at least 1``) when ``entry`` does not."""
        lead = f"{what} " if what else ""
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(
                entry,
                f"{lead}must be an integer, got {excerpt(v)}"
                if what
                else f"expected an integer, got {excerpt(v)}",
            )
        if v < minimum:
            raise self.fail(entry, f"{lead}must be at least {minimum}, got {v}")
        if v > maximum:
            raise self.fail(entry, f"{lead}must be at most {maximum}, got {excerpt(v)}")
        return v

    def vec(self, v: Any, entry: str, n: int = 3, maximum: float = MAX_COORD) -> tuple[float, ...]:
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(entry, f"expected a list of {n} numbers, got {excerpt(v)}")
        return tuple(self.number(x, entry, minimum=None, maximum=maximum) for x in v)


def kind(v: Any) -> str:
    """What a value is, for a message: ``nothing``, ``str``, ``list``, ..."""
    return "nothing" if v is None else type(v).__name__
