"""The robots' collision bodies, read once from their models (`models/robots/*.sdf`): the plant, the clearance
checks, the planner's world and the deconfliction all use these numbers, so they cannot drift apart."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"


@dataclass(frozen=True)
class Body:
    """A robot's collision geometry in its body frame: an upright cylinder standing on the floor (ground) or a
    sphere about the body origin (aerial). `height` is the cylinder's length (None for a sphere), m."""
    shape: str
    radius: float
    height: float | None = None


def read_body(sdf: Path, collision: str) -> Body:
    """The `cylinder` or `sphere` geometry of the collision element named `collision` in an SDF file."""
    root = ET.parse(sdf).getroot()
    element = next((c for c in root.iter("collision") if c.get("name") == collision), None)
    if element is None:
        raise ValueError(f"{sdf}: no collision element named {collision!r}")
    geometry = element.find("geometry")
    for shape in ("cylinder", "sphere"):
        g = geometry.find(shape) if geometry is not None else None
        if g is not None:
            length = g.findtext("length")
            return Body(shape, float(g.findtext("radius")), None if length is None else float(length))
    raise ValueError(f"{sdf}: collision {collision!r} is neither a cylinder nor a sphere")


BODIES = {"ground": read_body(MODELS_DIR / "robots" / "ground_robot.sdf", "base_collision"),
          "aerial": read_body(MODELS_DIR / "robots" / "aerial_robot.sdf", "body_collision")}
ROBOT_RADIUS = {kind: body.radius for kind, body in BODIES.items()}  # m
