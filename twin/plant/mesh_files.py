"""Scene meshes as Drake `Mesh` shapes where Drake would not take the file as it is: an OBJ without vertex normals
and a binary glTF (.glb), both converted in memory (the user's files are never touched)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Mesh


def obj_with_normals(path: str, scale: float):
    """A Drake Mesh of an OBJ file; Drake needs vertex normals, so a file without them gets face normals
    computed here and is passed in memory (the file on disk is not touched)."""
    text = Path(path).read_text(errors="replace")
    if any(line.startswith("vn ") for line in text.splitlines()):
        return Mesh(path, scale)
    from pydrake.common import MemoryFile
    from pydrake.geometry import InMemoryMesh
    from .geometry import obj_triangles
    V, F = obj_triangles(text)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    lines = [f"v {x:.6g} {y:.6g} {z:.6g}" for x, y, z in V] + [f"vn {x:.4g} {y:.4g} {z:.4g}" for x, y, z in n]
    lines += [f"f {a + 1}//{k + 1} {b + 1}//{k + 1} {c + 1}//{k + 1}" for k, (a, b, c) in enumerate(F)]
    data = ("\n".join(lines) + "\n").encode()
    return Mesh(InMemoryMesh(mesh_file=MemoryFile(data, ".obj", Path(path).name)), scale)


def glb_as_gltf(path: str, scale: float):
    """A Drake Mesh of a binary glTF (.glb) file. RenderEngineVtk reads only .gltf, so the file's JSON and
    binary chunks become one self-contained .gltf in memory (its buffer as a data URI): the same content."""
    import base64
    import json
    import struct
    from pydrake.common import MemoryFile
    from pydrake.geometry import InMemoryMesh
    data = Path(path).read_bytes()
    magic, _, length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        raise ValueError(f"{Path(path).name} is not a binary glTF file")
    offset, doc, binary = 12, None, b""
    while offset < length:
        size, kind = struct.unpack_from("<I4s", data, offset)
        chunk = data[offset + 8:offset + 8 + size]
        if kind == b"JSON":
            doc = json.loads(chunk)
        elif kind == b"BIN\x00":
            binary = chunk
        offset += 8 + size
    for buffer in doc.get("buffers", []):
        if "uri" not in buffer:  # the GLB-stored buffer
            buffer["uri"] = "data:application/octet-stream;base64," + base64.b64encode(binary).decode()
    gltf = json.dumps(doc).encode()
    return Mesh(InMemoryMesh(mesh_file=MemoryFile(gltf, ".gltf", Path(path).stem + ".gltf")), scale)
