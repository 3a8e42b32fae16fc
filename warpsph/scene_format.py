"""The scene format's reference (``docs/scene-format.md``), generated from the scene's JSON Schema:
every key with its type, default, bounds and description, one table per section, so that the
reference cannot drift from what the reader accepts (``warpsph schema --markdown``)."""

from __future__ import annotations

import json

from warpsph.config import scene_schema

BOUNDS = (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<"))


def _ref(schema: dict) -> str | None:
    ref = schema.get("$ref")
    return ref.rsplit("/", 1)[1] if ref else None


def _kind(schema: dict, defs: dict) -> tuple[str, str]:
    """(type, bounds) of a property's schema, in words."""
    if (name := _ref(schema)) is not None:
        return f"[{name}](#{name.lower()})", ""
    if "anyOf" in schema or "oneOf" in schema:
        options = [_kind(s, defs) for s in schema.get("anyOf", schema.get("oneOf"))]
        return " or ".join(k for k, _ in options), "; ".join(b for _, b in options if b)
    if "const" in schema:
        return f"`{json.dumps(schema['const'])}`", ""
    if "enum" in schema:
        return " or ".join(f"`{json.dumps(v)}`" for v in schema["enum"]), ""
    kind = schema.get("type", "any")
    if kind == "array":
        items = schema.get("prefixItems")
        if items:
            inner = [_kind(s, defs) for s in items]
            return f"[{', '.join(k for k, _ in inner)}]", "; ".join(dict.fromkeys(b for _, b in inner if b))
        inner_kind, inner_bounds = _kind(schema.get("items", {}), defs)
        return f"list of {inner_kind}", inner_bounds
    bounds = " ".join(f"{sign} {schema[key]:g}" for key, sign in BOUNDS if key in schema)
    if "multipleOf" in schema:
        bounds += f" (a multiple of {schema['multipleOf']})"
    if "pattern" in schema:
        bounds += f"matching `{schema['pattern']}`"
    return {"number": "number", "integer": "integer", "string": "text", "boolean": "true/false"}.get(kind, kind), bounds


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def scene_reference() -> str:
    """The Markdown reference of every key of a scene file."""
    schema = scene_schema()
    defs = schema.get("$defs", {})
    sections = [("Scene", schema)] + sorted(defs.items())
    lines = [
        "# The scene format",
        "",
        "Generated from the scene's JSON Schema by `warpsph schema --markdown` (do not edit by hand;",
        "`tests/test_safety.py` checks that it is current). SI units throughout; y is up. Unknown keys,",
        "keys given twice, text where a number goes and numbers out of their bounds are refused with one",
        "line naming the key.",
    ]
    for name, model in sections:
        lines += ["", f"## {name}", "", _cell(model.get("description", "")), ""]
        lines += ["| key | type | default | bounds | meaning |", "| --- | --- | --- | --- | --- |"]
        required = set(model.get("required", ()))
        for key, prop in model.get("properties", {}).items():
            kind, bounds = _kind(prop, defs)
            default = prop.get("default")
            default = "required" if key in required else "its defaults" if isinstance(default, dict) else (
                f"`{json.dumps(default)}`")  # fmt: skip
            meaning = _cell(prop.get("description", ""))
            lines.append(f"| `{key}` | {_cell(kind)} | {_cell(default)} | {_cell(bounds)} | {meaning} |")
    return "\n".join(lines) + "\n"
