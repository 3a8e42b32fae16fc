"""The one reader of every input a command takes: scene files and their ``extends:``, ``--set``
overrides, sweeps and studies, and a run folder's resolved scene, manifest and JSON records.

Every YAML text goes through the same steps, each bounded before the next goes far:

1. the file's size (``MAX_FILE_BYTES``) and its encoding (UTF-8 text, no NUL bytes);
2. the YAML graph, composed with ``yaml.SafeLoader`` under a nesting bound (``MAX_DEPTH``), then
   measured as the tree it would expand to: aliases count as many times as they are used
   (``MAX_NODES``, which stops an alias bomb), an alias inside itself is refused, and so is a key
   written twice in one mapping (YAML 1.2 forbids it; PyYAML would keep the last silently);
3. the values constructed, of JSON's kinds only (a YAML date, set or binary is refused by key);
4. the pydantic model validated in strict mode from JSON: no boolean where a number goes, no
   string where a number goes (so a plain ``nan`` or ``on`` is an error, not NaN or 1.0);
5. every number of the validated model finite and representable in float32 (nonzero values below
   ``FLOAT32_FLOOR`` in magnitude would round to 0 on the device, above ``FLOAT32_CEILING`` to inf).

Every refusal is a :class:`~warpsph.errors.ConfigError` of one line naming the file, the key or the
value and the fix; the command line turns it into exit code 2.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from warpsph.config import NAME_PATTERN, Scene
from warpsph.errors import ConfigError

MAX_FILE_BYTES = 1 << 20  # a scene, sweep or study: the largest in configs/ is a few kB
MAX_RECORD_BYTES = 64 << 20  # a run's manifest.json or another JSON record it wrote
MAX_DEPTH = 32  # nesting of mappings and lists (a scene nests at most 5 deep)
MAX_NODES = 100_000  # values of the expanded tree, aliases counted at every use
MAX_EXTENDS = 8  # scenes in one chain of ``extends:``
FLOAT32_FLOOR = 1.0e-30  # float32's smallest normal number is 1.2e-38
FLOAT32_CEILING = 1.0e30  # float32's largest is 3.4e38; products of two such values must stay finite

M = TypeVar("M", bound=BaseModel)


# -- YAML text → plain data -------------------------------------------------------------------------
class _BoundedLoader(yaml.SafeLoader):
    """``SafeLoader`` whose composer refuses nesting deeper than ``MAX_DEPTH`` while it composes
    (before Python's recursion limit is near), and which reads numbers as YAML 1.2 does: ``1e-3``
    and ``1.0e6`` are floats (YAML 1.1, PyYAML's, wants a dot and a signed exponent, and leaves
    them strings); ``nan`` and ``inf`` stay strings (``.nan`` and ``.inf`` are the floats)."""

    depth = 0

    def compose_node(self, parent, index):
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise ConfigError(
                    f"line {mark.line + 1}: nested deeper than {MAX_DEPTH} levels; a scene needs at most a few"
                )
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


FLOAT_TAG = "tag:yaml.org,2002:float"
_BoundedLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_BoundedLoader.add_implicit_resolver(  # after the integers', which match first where both do
    FLOAT_TAG,
    re.compile(
        r"^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?|[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
    list("-+0123456789."),
)


def _where(source: str, node: yaml.Node) -> str:
    return f"{source}: line {node.start_mark.line + 1}"


def _check_graph(root: yaml.Node, source: str) -> None:
    """Walk the composed graph once per distinct node (iteratively: an alias chain may be long):
    the expanded tree's size and depth, recursive aliases, duplicate keys."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        children = _children(node)
        if done:
            on_path.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            if size[key] > MAX_NODES:
                raise ConfigError(
                    f"{_where(source, node)}: expands to more than {MAX_NODES} values (aliases counted at every "
                    "use); write the values out or use fewer aliases"
                )
            if depth[key] > MAX_DEPTH:
                raise ConfigError(
                    f"{_where(source, node)}: nested deeper than {MAX_DEPTH} levels through aliases; "
                    "a scene needs at most a few"
                )
            continue
        if key in size:
            continue
        if key in on_path:
            raise ConfigError(f"{_where(source, node)}: an alias refers to the value it is inside; remove it")
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, yaml.Node] = {}
            for k, _ in node.value:
                if isinstance(k, yaml.ScalarNode) and k.value != "<<":
                    if k.value in seen:
                        raise ConfigError(
                            f"{_where(source, k)}: key {k.value!r} is given twice in one mapping (first on line "
                            f"{seen[k.value].start_mark.line + 1}); keep one"
                        )
                    seen[k.value] = k
        on_path.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in size)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _plain(value: Any, where: str, source: str) -> None:
    """Refuse what JSON has no kind for (YAML dates, sets, binary; keys that are not names)."""
    stack = [(value, where)]
    while stack:
        item, at = stack.pop()
        if isinstance(item, dict):
            for k, v in item.items():
                if not isinstance(k, str):
                    raise ConfigError(f"{source}{': ' + at if at else ''}: key {k!r} is not a name; write keys as text")
                stack.append((v, f"{at}.{k}" if at else k))
        elif isinstance(item, list):
            stack.extend((v, f"{at}.{i}") for i, v in enumerate(item))
        elif not (item is None or isinstance(item, bool | int | float | str)):
            kind = type(item).__name__
            raise ConfigError(
                f"{source}{': ' + at if at else ''}: {item!r} is a YAML {kind}, which no key takes; quote it if text "
                "is meant"
            )


def parse_yaml(text: str, source: str) -> Any:
    """Plain data (mappings, lists, strings, numbers, booleans, None) from a YAML text, bounded."""
    loader = None
    try:
        loader = _BoundedLoader(text)  # reads the text's first characters already
        node = loader.get_single_node()
        if node is None:
            return None
        _check_graph(node, source)
        data = loader.construct_document(node)
    except ConfigError as exc:
        message = str(exc)
        raise ConfigError(message if message.startswith(source) else f"{source}: {message}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{source}:{where} YAML syntax error: {problem}") from None
    finally:
        if loader is not None:
            loader.dispose()
    _plain(data, "", source)
    return data


def read_text(path: Path, limit: int = MAX_FILE_BYTES, what: str = "a YAML file") -> str:
    """A file's UTF-8 text, refused when missing, larger than ``limit`` bytes, binary or not UTF-8."""
    if not path.is_file():
        raise ConfigError(f"{path}: file not found; check the path")
    size = path.stat().st_size
    if size > limit:
        raise ConfigError(f"{path}: {size} bytes, more than {what} may have ({limit}); give the right file")
    raw = path.read_bytes()[: limit + 1]
    if b"\0" in raw:
        raise ConfigError(f"{path}: a binary file, not {what}; give the right file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); save it as UTF-8"
        ) from None


def read_yaml(path: Path) -> dict:
    """A YAML file's top-level mapping, through every bound of :func:`parse_yaml`."""
    data = parse_yaml(read_text(path), str(path))
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys at the top level")
    return data


def read_json(path: Path, what: str) -> dict:
    """A JSON record a run wrote (its manifest, a sweep's record), checked to be one whole object."""
    text = read_text(path, MAX_RECORD_BYTES, what)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: {what} is damaged (line {exc.lineno}: {exc.msg}); rerun to write it anew") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: {what} is damaged (not a JSON object); rerun to write it anew")
    return data


# -- plain data → a validated model -----------------------------------------------------------------
BOUNDS = {"greater_than": ">", "greater_than_equal": "≥", "less_than": "<", "less_than_equal": "≤"}


def _format_error(error: ValidationError, source: str) -> str:
    first = error.errors()[0]
    where = ".".join(str(p) for p in first["loc"] if not str(p).startswith(("function-after", "tagged")))
    more = f" (and {error.error_count() - 1} more)" if error.error_count() > 1 else ""
    message = first["msg"].removeprefix("Value error, ")
    given = first.get("input")
    if first["type"] == "extra_forbidden":
        message = "unknown key; remove it or check its spelling (`warpsph schema` lists the keys)"
    elif isinstance(given, bool) and first["type"] in ("float_type", "int_type", "int_from_float"):
        message = f"{given} is a YAML boolean (true/false/on/off/yes/no), not a number; give a number"
    elif isinstance(given, str) and first["type"] in ("float_type", "int_type", "finite_number"):
        message = f"{given!r} is text, not a number; give a finite number without quotes"
    elif first["type"] in BOUNDS and isinstance(given, int | float):
        limit = next(iter(first.get("ctx", {}).values()), "")
        message = f"{given:g} is out of range: it must be {BOUNDS[first['type']]} {limit:g}"
    elif first["type"] == "string_pattern_mismatch" and first.get("ctx", {}).get("pattern") == NAME_PATTERN:
        message = (
            f"{given!r} is not a name (it names a folder): letters, digits, '_', '.' and '-', at most 100, "
            "not starting with '.' or '-'"
        )
    elif first["type"] == "string_pattern_mismatch":
        message = f"{given!r} is not one of the forms this key takes ({first['ctx']['pattern']})"
    elif first["type"] in ("float_type", "int_type", "string_type", "bool_type", "tuple_type", "list_type",
                           "dict_type", "model_type", "literal_error"):  # fmt: skip
        message = f"{message}, not {json.dumps(given)[:60]}"
    return f"{source}: {where or '<top>'}: {message}{more}"


def _non_finite(data: Any, path: str = "") -> tuple[str, float] | None:
    """The first key (dotted path) whose number is NaN, infinite, lost in float32, or an integer
    beyond 64 bits, and its value."""
    stack = [(data, path)]
    while stack:
        item, at = stack.pop()
        if isinstance(item, float) and (
            not math.isfinite(item) or abs(item) > FLOAT32_CEILING or 0.0 < abs(item) < FLOAT32_FLOOR
        ):
            return at, item
        if isinstance(item, int) and not isinstance(item, bool) and abs(item) > 2**63:
            return at, item
        children = item.items() if isinstance(item, dict) else enumerate(item) if isinstance(item, list | tuple) else ()
        stack.extend((v, f"{at}.{k}" if at else str(k)) for k, v in children)
    return None


def _refuse_non_finite(data: Any, source: str) -> None:
    found = _non_finite(data)
    if found:
        key, value = found
        if isinstance(value, int):  # too large for float32 and for a float64 to format
            raise ConfigError(
                f"{source}: {key}: an integer of {len(str(abs(value)))} digits is beyond what any key takes; give a "
                "value in physical units (SI)"
            )
        if not math.isfinite(value):
            raise ConfigError(f"{source}: {key}: {value} is not a finite number; give a finite value")
        raise ConfigError(
            f"{source}: {key}: {value:g} is beyond what float32 holds (|x| from {FLOAT32_FLOOR:g} to "
            f"{FLOAT32_CEILING:g}, or 0); give a value in physical units (SI)"
        )


def validate(model: type[M], data: Any, source: str, context: dict | None = None) -> M:
    """``data`` validated as ``model``, strictly, and every number of the result finite."""
    _refuse_non_finite(data, source)
    try:
        text = json.dumps(data, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: not plain data ({exc}); give numbers, text, lists and mappings") from None
    try:
        result = model.model_validate_json(text, strict=True, context=context)
    except ValidationError as exc:
        raise ConfigError(_format_error(exc, source)) from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deep; a scene needs at most a few levels") from None
    _refuse_non_finite(result.model_dump(mode="python"), source)
    return result


def load_model(model: type[M], path: Path) -> M:
    """A YAML file (a study, a sweep) read and validated as ``model``."""
    return validate(model, read_yaml(path), str(path))


# -- scenes: extends, overrides ---------------------------------------------------------------------
def deep_merge(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` applied: mappings merge key by key, anything else replaces."""
    merged = dict(base)
    for key, value in changes.items():
        merged[key] = deep_merge(merged[key], value) if isinstance(value, dict) and isinstance(
            merged.get(key), dict) else value  # fmt: skip
    return merged


def read_scene_yaml(path: Path, chain: tuple[Path, ...] = ()) -> dict:
    """A scene mapping; ``extends: other.yaml`` (relative to this file) starts from another scene,
    at most ``MAX_EXTENDS`` files in a chain."""
    data = read_yaml(path)
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base.strip():
        raise ConfigError(f"{path}: extends: {base!r} is not a file name; give the path of a scene file")
    base_path = (path.parent / base).resolve()
    if base_path in chain or base_path == path.resolve():
        raise ConfigError(f"{path}: extends: {base} extends itself; remove the loop")
    if len(chain) + 1 >= MAX_EXTENDS:
        raise ConfigError(f"{path}: extends: more than {MAX_EXTENDS} scenes in a chain; extend a scene nearer the base")
    return deep_merge(read_scene_yaml(base_path, (*chain, path.resolve())), data)


def parse_override(text: str) -> tuple[list[str], Any]:
    """``a.b.0.c=VALUE`` → (path, value), the value read as YAML with the bounds of any scene text."""
    key, sep, value = text.partition("=")
    path = key.strip().split(".")
    if not sep or not all(part.strip() for part in path):
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. --set particles.spacing=0.005")
    if len(path) > MAX_DEPTH:
        raise ConfigError(f"--set {key}: more than {MAX_DEPTH} levels; a scene key has at most a few")
    return [part.strip() for part in path], parse_yaml(value, f"--set {key}")


def apply_override(data: dict, path: list[str], value: Any) -> None:
    """Set ``data[path[0]][path[1]]... = value``, creating mappings on the way; list items by index."""
    node: Any = data
    for i, part in enumerate(path):
        last = i == len(path) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ConfigError(
                    f"--set {'.'.join(path)}: {part!r} is not an index of the list at "
                    f"{'.'.join(path[:i]) or '<top>'} (length {len(node)})"
                )
            key: Any = int(part)
        elif isinstance(node, dict):
            key = part
        else:
            raise ConfigError(f"--set {'.'.join(path)}: {'.'.join(path[:i])} is not a mapping")
        if last:
            node[key] = value
        else:
            if isinstance(node, dict) and (key not in node or node[key] is None):
                node[key] = {}
            node = node[key]


def scene_from_dict(data: Any, source: str = "<scene>", base_dir: Path | None = None) -> Scene:
    """A scene mapping validated (relative file paths in it taken from ``base_dir``)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of scene keys at the top level")
    return validate(Scene, data, source, {"base_dir": base_dir})


def scene_with(path: Path, changes: dict[str, Any], source: str | None = None) -> Scene:
    """The scene file at ``path`` with ``{"a.b": value}`` changes applied, validated."""
    data = read_scene_yaml(path)
    for key, value in changes.items():
        apply_override(data, key.split("."), value)
    return scene_from_dict(data, source or str(path), path.parent)


def load_scene(path: str | Path, overrides: list[str] = ()) -> Scene:
    """Read, override and validate a scene file."""
    path = Path(path)
    data = read_scene_yaml(path)
    for text in overrides:
        apply_override(data, *parse_override(text))
    return scene_from_dict(data, str(path), path.parent)


# -- a run folder's own files -----------------------------------------------------------------------
RESOLVED_SCENE = "scene.resolved.yaml"
MANIFEST = "manifest.json"


def run_scene_file(run_dir: Path) -> Scene:
    """The resolved scene a run wrote into its folder."""
    path = run_dir / RESOLVED_SCENE
    if not path.is_file():
        raise ConfigError(f"{run_dir}: not a run folder (no {RESOLVED_SCENE}); pass the folder a run wrote")
    return scene_from_dict(read_yaml(path), str(path))


def read_manifest(run_dir: Path) -> dict | None:
    """The run's ``manifest.json`` (None where there is none yet), checked to hold what is read of it."""
    path = run_dir / MANIFEST
    if not path.exists():
        return None
    manifest = read_json(path, "the run's manifest")
    if not isinstance(manifest.get("status"), str):
        raise ConfigError(f"{path}: the run's manifest is damaged (no status); rerun with --overwrite")
    return manifest


def check_frame(frame: dict, where: str) -> dict:
    """A stored frame as read back, checked before use: a time, positions (n, 3), finite, and
    every other per-particle array n rows long."""
    import numpy as np

    position = np.asarray(frame.get("position", np.zeros((0, 3))))
    if position.ndim != 2 or position.shape[1] != 3 or not np.isfinite(position).all():
        raise ConfigError(f"{where}: its positions are not finite (n, 3) numbers; the run is damaged")
    if not np.isfinite(np.asarray(frame.get("time", np.nan), dtype=float)).all():
        raise ConfigError(f"{where}: it has no finite time; the run is damaged")
    rows = {name: len(v) for name, v in frame.items() if np.ndim(v) >= 1}
    wrong = [name for name, n in rows.items() if n != len(position)]
    if wrong:
        raise ConfigError(
            f"{where}: {wrong[0]} has {rows[wrong[0]]} rows for {len(position)} particles; the run is damaged"
        )
    return frame
