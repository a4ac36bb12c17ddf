"""A scenario and the files it names, as bytes a worker on another machine can unpack (issue 18, Ray sweeps).

`pack_scenario(path)` returns {relative name: bytes}: "scenario.yaml" (the file, with each model `file` that is
not a `package://` URL rewritten to its packed name) and, for each such model, every file of its folder (an
OBJ's .mtl, a glTF's .bin, an SDF's meshes). `package://twin_models/...` files come with twin itself (the
executor ships the repository's code and `models/`), so they are not packed. `unpack` writes them under a
folder and returns the scenario's path there.
"""
from __future__ import annotations

from pathlib import Path

import yaml

from .typed_yaml import ConfigError

LIMIT_BYTES = 200 * 2**20  # a model folder larger than this is a mistake (a home folder), not a scene


def folder_files(folder: Path) -> dict[str, bytes]:
    files = {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
    if sum(map(len, files.values())) > LIMIT_BYTES:
        raise ConfigError(folder, "", f"holds more than {LIMIT_BYTES >> 20} MB: put the model in a folder of "
                                      "its own to ship it to the workers")
    return files


def pack_scenario(path) -> dict[str, bytes]:
    """{name: bytes} of the scenario at `path` and of the model folders it names (see the module's doc)."""
    path = Path(path)
    data = yaml.safe_load(path.read_text()) or {}
    files: dict[str, bytes] = {}
    models = ((data.get("environment") or {}).get("models") or []) if isinstance(data, dict) else []
    for i, model in enumerate(models):
        name = model.get("file") if isinstance(model, dict) else None
        if not isinstance(name, str) or not name or name.startswith("package://"):
            continue
        source = Path(name) if Path(name).is_absolute() else path.parent / name
        prefix = f"models_{i}"
        files.update({f"{prefix}/{k}": v for k, v in folder_files(source.parent).items()})
        model["file"] = f"{prefix}/{source.name}"
    files["scenario.yaml"] = yaml.safe_dump(data, sort_keys=False).encode()
    return files


def unpack(files: dict[str, bytes], folder) -> Path:
    """Write `files` under `folder`; the scenario's path there."""
    folder = Path(folder)
    for name, data in files.items():
        target = folder / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return folder / "scenario.yaml"
