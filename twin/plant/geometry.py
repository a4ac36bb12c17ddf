"""The environment as triangles, exported from the SceneGraph (what every visibility backend must agree on).

Only perception geometry counts (what a camera sees), and the robots' own geometry is left out.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import Box, Cylinder, GeometrySet, Mesh, Role, Sphere


def box_triangles(size) -> tuple[np.ndarray, np.ndarray]:
    """A box centred at the origin: (8, 3) vertices and (12, 3) outward, counter-clockwise faces."""
    h = np.asarray(size, float) / 2
    V = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return V, F


def cylinder_triangles(radius: float, length: float, sides: int = 24):
    a = np.linspace(0, 2 * math.pi, sides, endpoint=False)
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    V = np.vstack([np.column_stack([ring, np.full(sides, -length / 2)]),
                   np.column_stack([ring, np.full(sides, length / 2)]), [[0, 0, -length / 2], [0, 0, length / 2]]])
    F = []
    for i in range(sides):
        j = (i + 1) % sides
        F += [[i, j, sides + j], [i, sides + j, sides + i], [2 * sides, j, i], [2 * sides + 1, sides + i, sides + j]]
    return V, np.array(F)


def sphere_triangles(radius: float, n: int = 12):
    th = np.linspace(0, math.pi, n + 1)
    ph = np.linspace(0, 2 * math.pi, 2 * n, endpoint=False)
    V = np.array([[radius * math.sin(t) * math.cos(p), radius * math.sin(t) * math.sin(p), radius * math.cos(t)]
                  for t in th for p in ph])
    m = 2 * n
    F = []
    for i in range(n):
        for j in range(m):
            a, b, c, d = i * m + j, i * m + (j + 1) % m, (i + 1) * m + j, (i + 1) * m + (j + 1) % m
            F += [[a, c, b], [b, c, d]]
    return V, np.array(F)


def obj_triangles(text: str, scale3=(1.0, 1.0, 1.0)):
    """The triangles of an OBJ file ('v' and 'f' lines; polygons fan-triangulated, negative indices allowed)."""
    V, F = [], []
    for line in text.splitlines():
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            V.append([float(x) for x in p[1:4]])
        elif p[0] == "f":
            idx = [int(t.split("/")[0]) for t in p[1:]]
            idx = [i - 1 if i > 0 else len(V) + i for i in idx]
            F += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    return np.array(V, float).reshape(-1, 3) * np.asarray(scale3), np.array(F, dtype=np.int64).reshape(-1, 3)


# glTF is y-up; Drake turns a glTF mesh so that its +y is the world's +z (x stays): (x, y, z) -> (x, -z, y)
R_DRAKE_GLTF = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def gltf_triangles(source, scale3=(1.0, 1.0, 1.0), *, file_type: str | None = None):
    """The triangles of a .gltf / .glb file or in-memory .gltf bytes (every mesh of its scene, node transforms
    applied; trimesh reads it) in Drake's frame for that file."""
    import io

    import trimesh
    if isinstance(source, bytes):
        mesh = trimesh.load(io.BytesIO(source), file_type=file_type or "gltf", force="mesh")
    else:
        mesh = trimesh.load(source, force="mesh")
    V = np.asarray(mesh.vertices, float) @ R_DRAKE_GLTF.T
    return V * np.asarray(scale3), np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)


def shape_triangles(shape):
    if isinstance(shape, Box):
        return box_triangles([shape.width(), shape.depth(), shape.height()])
    if isinstance(shape, Cylinder):
        return cylinder_triangles(shape.radius(), shape.length())
    if isinstance(shape, Sphere):
        return sphere_triangles(shape.radius())
    if isinstance(shape, Mesh) and shape.extension().lower() in (".gltf", ".glb"):
        src = shape.source()
        if src.is_in_memory():
            return gltf_triangles(bytes(src.in_memory().mesh_file.contents()), shape.scale3())
        return gltf_triangles(src.path(), shape.scale3())
    if isinstance(shape, Mesh):
        src = shape.source()
        text = src.in_memory().mesh_file.contents().decode() if src.is_in_memory() else open(src.path()).read()
        if shape.extension().lower() != ".obj":
            raise ValueError(f"only OBJ and glTF meshes can be exported for visibility, got {shape.extension()}")
        return obj_triangles(text, shape.scale3())
    raise ValueError(f"unsupported shape for visibility: {type(shape).__name__}")


def environment_triangles(query_object, *, exclude_frames=()) -> tuple[np.ndarray, np.ndarray]:
    """World-frame (V, F) of every perception geometry not on one of `exclude_frames` (the robots)."""
    inspector = query_object.inspector()
    exclude = set(exclude_frames)
    Vs, Fs, n = [], [], 0
    for gid in inspector.GetGeometryIds(GeometrySet(inspector.GetAllGeometryIds()), Role.kPerception):
        if inspector.GetFrameId(gid) in exclude:
            continue
        V, F = shape_triangles(inspector.GetShape(gid))
        X_WG = query_object.GetPoseInWorld(gid)
        Vs.append(V @ X_WG.rotation().matrix().T + X_WG.translation())
        Fs.append(F + n)
        n += len(V)
    if not Vs:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.vstack(Vs), np.vstack(Fs)
