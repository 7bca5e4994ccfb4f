"""JSON Schemas of every bus message, written to schemas/json/ for robots in other languages."""

from __future__ import annotations

import json
from pathlib import Path

from schemas.messages import ALL_MESSAGES
from schemas.population_messages import POPULATION_MESSAGES

SCHEMA_DIR = Path(__file__).parent / "json"


def rendered_schemas() -> dict[str, str]:
    """File name -> schema text, for every message kind."""
    rendered = {}
    for model in (*ALL_MESSAGES, *POPULATION_MESSAGES):
        kind = model.model_fields["kind"].default
        schema = model.model_json_schema()
        schema["$id"] = f"talkbots/{kind}.schema.json"
        rendered[f"{kind}.schema.json"] = json.dumps(schema, indent=2, sort_keys=True) + "\n"
    return rendered


def export(directory: Path = SCHEMA_DIR) -> tuple[list[Path], list[Path]]:
    """Every message's schema written; the schemas of messages that are gone removed. The
    paths written and removed."""
    rendered = rendered_schemas()
    stale = [p for p in sorted(directory.glob("*.schema.json")) if p.name not in rendered]
    for path in stale:
        path.unlink()
    return write_documents(directory, rendered), stale


def write_documents(directory: Path, documents: dict[str, str]) -> list[Path]:
    """Each document into its file in `directory`; the paths written."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in documents.items():
        path = directory / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
