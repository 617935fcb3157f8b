"""NPI model folders: ``model.safetensors`` (weights) + ``npi.json`` (config and metadata).

No pickle: loading a folder from a stranger reads tensors and JSON only.
"""

from __future__ import annotations

import json
from pathlib import Path

from lfdkit.programs.npi.errors import ModelFileError
from lfdkit.programs.npi.model import NPI, NPIConfig

SCHEMA = "lfdkit.npi/1"
WEIGHTS = "model.safetensors"
META = "npi.json"


def save(model: NPI, folder: str | Path, meta: dict | None = None) -> Path:
    """Write ``model`` (and JSON-serialisable ``meta``) into ``folder``; returns the folder."""
    from safetensors.torch import save_file

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tensors = {k: v.detach().contiguous().clone() for k, v in model.state_dict().items()}
    save_file(tensors, str(folder / WEIGHTS))
    doc = {"schema": SCHEMA, "config": model.config.to_dict(), "meta": meta or {}}
    (folder / META).write_text(json.dumps(doc, indent=2) + "\n")
    return folder


def load(folder: str | Path) -> tuple[NPI, dict]:
    """Read a model folder written by :func:`save`; returns ``(model, meta)``."""
    from safetensors.torch import load_file

    folder = Path(folder)
    for name in (WEIGHTS, META):
        if not (folder / name).is_file():
            raise ModelFileError(f"{folder}: no {name} (not an NPI model folder)")
    try:
        doc = json.loads((folder / META).read_text())
    except json.JSONDecodeError as err:
        raise ModelFileError(f"{folder / META}: not JSON ({err})") from None
    if doc.get("schema") != SCHEMA:
        raise ModelFileError(f"{folder / META}: schema {doc.get('schema')!r}, expected {SCHEMA!r}")
    model = NPI(NPIConfig(**doc["config"]))
    tensors = load_file(str(folder / WEIGHTS))
    expected = model.state_dict()
    for k, v in expected.items():
        if k not in tensors or tuple(tensors[k].shape) != tuple(v.shape):
            got = tuple(tensors[k].shape) if k in tensors else "missing"
            raise ModelFileError(f"{folder / WEIGHTS}: tensor {k} is {got}, expected "
                                 f"{tuple(v.shape)}")
    model.load_state_dict(tensors)
    return model, doc.get("meta", {})
