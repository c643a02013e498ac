"""JSON Schema of the spec, generated from the pydantic models (the committed file must match)."""

from __future__ import annotations

import json
from typing import Any

from roachevo.spec.model import Spec

SCHEMA_FILE = "schemas/roachevo-spec.schema.json"
SCHEMA_ID = "https://roachevo.dev/schemas/roachevo-spec.schema.json"


def json_schema() -> dict[str, Any]:
    """The spec's JSON Schema (draft 2020-12) as a dict."""
    schema = Spec.model_json_schema(mode="validation")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        **schema,
    }


def schema_text() -> str:
    """The schema as stable, pretty JSON text with a trailing newline."""
    return json.dumps(json_schema(), indent=2, sort_keys=True) + "\n"
