"""JSON Schema of the spec, generated from the pydantic models (the committed file must match)."""

from __future__ import annotations

import json
from typing import Any

from pydantic import BaseModel

from roachevo.spec.model import Spec

SCHEMA_FILE = "schemas/roachevo-spec.schema.json"
SCHEMA_ID = "https://roachevo.dev/schemas/roachevo-spec.schema.json"


def model_schema(model: type[BaseModel], schema_id: str) -> dict[str, Any]:
    """A model's JSON Schema (draft 2020-12) as a dict."""
    schema = model.model_json_schema(mode="validation")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": schema_id,
        **schema,
    }


def json_schema() -> dict[str, Any]:
    """The spec's JSON Schema."""
    return model_schema(Spec, SCHEMA_ID)


def schema_text(schema: dict[str, Any] | None = None) -> str:
    """A schema (default: the spec's) as stable, pretty JSON text with a trailing newline."""
    return json.dumps(json_schema() if schema is None else schema, indent=2, sort_keys=True) + "\n"
