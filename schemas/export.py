"""JSON schemas of every registered message, as the MCAP recorder registers them (encoding "jsonschema").

``python -m mulebot.schemas.export OUT_DIR`` writes one ``<Model>.json`` per registered model.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mulebot.schemas.base import StrictModel
from mulebot.schemas.foxglove import FoxgloveMessage
from mulebot.schemas.registry import all_models

SCHEMA_ENCODING = "jsonschema"
"""The MCAP schema encoding of every schema here; messages are encoded as "json"."""


def schema_for(model: type[StrictModel]) -> tuple[str, str]:
    """(schema name, schema text) of ``model``: ``mulebot.<Model>`` with pydantic's JSON schema, or
    ``foxglove.<Message>`` with Foxglove's official schema text."""
    if issubclass(model, FoxgloveMessage):
        return model.schema_name(), model.official_schema()
    text = json.dumps(model.model_json_schema(), indent=2, sort_keys=True) + "\n"
    return model.schema_name(), text


def export_json_schemas(out_dir: Path) -> list[Path]:
    """Write ``<Model>.json`` for every registered model into ``out_dir``; the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for model in all_models():
        path = out_dir / f"{model.__name__}.json"
        path.write_text(schema_for(model)[1], encoding="utf-8")
        paths.append(path)
    return paths


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m mulebot.schemas.export OUT_DIR")
    for written in export_json_schemas(Path(sys.argv[1])):
        print(written)
