"""Pure: a message's JSON Schema rewritten into the subset that Foxglove's and Lichtblick's reader takes.

Their reader (``parseJsonSchema`` of their ``mcap-support`` package) turns a channel's JSON Schema into the
field types that the Plot and Raw Messages panels resolve paths against. It reads only an object's
``properties``, each with a ``type`` (``boolean``, ``string``, ``number``, ``integer``, ``object``, ``array``
whose ``items`` has one of the first five), and refuses the whole channel on anything else. Pydantic's schemas
use more: ``$ref`` into ``$defs``, ``anyOf`` with ``null`` for an optional field, ``prefixItems`` for a tuple, and
``additionalProperties`` for a dict. :func:`foxglove_readable` rewrites those, keeping what each field is:

- a ``$ref`` becomes the definition it names;
- an optional field (``anyOf`` of a type and ``null``) becomes the type (a field left out reads as absent);
- a tuple (``prefixItems``) becomes an array of its first item's type (the stack's tuples are all of one type);
- a dict whose keys are listed (``propertyNames`` with an ``enum``: the joints, the feet) becomes an object with
  one property per key; a dict of any keys becomes an object with no properties, its values still in the
  messages (the Raw Messages panel shows them) but not plottable by path.
"""

from __future__ import annotations

from typing import Any

Schema = dict[str, Any]
READABLE_TYPES = frozenset({"boolean", "string", "number", "integer", "object", "array"})
"""A field's types the reader takes (an array's items: any of them but ``array``)."""
KEPT = ("type", "description", "title", "enum", "const", "contentEncoding")


def foxglove_readable(schema: Schema) -> Schema:
    """``schema`` (a pydantic model's ``model_json_schema``) in the subset the reader takes."""
    return _rewrite(schema, schema.get("$defs", {}))


def _rewrite(schema: Schema, defs: Schema) -> Schema:
    if "$ref" in schema:
        target = defs[schema["$ref"].rsplit("/", 1)[-1]]
        return _rewrite({**target, **{k: v for k, v in schema.items() if k != "$ref"}}, defs)
    alternatives = schema.get("anyOf") or schema.get("oneOf")
    if alternatives is not None and not all(isinstance(a.get("const"), int) for a in alternatives):
        present = [a for a in alternatives if a.get("type") != "null"]
        rest = {k: v for k, v in schema.items() if k not in ("anyOf", "oneOf", "default")}
        return _rewrite({**present[0], **rest}, defs)
    out: Schema = {k: schema[k] for k in KEPT if k in schema}
    if "oneOf" in schema:
        out["oneOf"] = schema["oneOf"]
    if schema.get("type") == "array":
        items = schema.get("prefixItems", [schema.get("items", {})])[0]
        out["items"] = _rewrite(items, defs)
    elif schema.get("type") == "object":
        out["properties"] = _properties(schema, defs)
    return out


def _properties(schema: Schema, defs: Schema) -> Schema:
    if "properties" in schema:
        return {name: _rewrite(field, defs) for name, field in schema["properties"].items()}
    values, keys = schema.get("additionalProperties"), schema.get("propertyNames", {}).get("enum")
    if isinstance(values, dict) and keys:
        return {key: _rewrite(values, defs) for key in keys}
    return {}


def unreadable_fields(schema: Schema, path: str = "") -> list[str]:
    """The paths of the fields the reader would refuse (empty: it takes the whole schema)."""
    if schema.get("type") != "object" or not isinstance(schema.get("properties"), dict):
        return [path or "(root)"]
    bad = []
    for name, field in schema["properties"].items():
        where = f"{path}.{name}" if path else name
        if isinstance(field.get("oneOf"), list) and all(isinstance(a.get("const"), int) for a in field["oneOf"]):
            continue
        kind = field.get("type")
        if kind not in READABLE_TYPES:
            bad.append(where)
        elif kind == "object":
            bad += unreadable_fields(field, where)
        elif kind == "array":
            items = field.get("items") or {}
            if items.get("type") not in READABLE_TYPES - {"array"}:
                bad.append(f"{where}[]")
            elif items["type"] == "object":
                bad += unreadable_fields(items, f"{where}[]")
    return bad
