"""Scenario -> one Drake diagram: MultibodyPlant + SceneGraph, the environment, the robots, their RgbdSensors.

`build_twin` reads like a recipe (drake/examples/hardware_sim): plant and scene graph, environment models,
robots with their joints, finalize, the fleet's tracking controller, renderer, sensors, optional Meshcat, build.
No LCM anywhere. A Simulator advances the diagram (the closed loop's fleet, `motion/tracking.py`); everywhere
else the robots are posed kinematically (`pose_robots`) and nothing integrates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import (Box, ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera,
                              LightParameter, MakeRenderEngineVtk, Mesh, RenderCameraCore, RenderEngineVtkParams)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import PlanarJoint, PrismaticJoint, RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from ..placement.camera import Camera
from ..scenario import camera_from_spec
from ..typed_yaml import ConfigError
from .bodies import MODELS_DIR, ROBOT_RADIUS
from .fleet_control import FleetController, tracking_limits
from .mesh_files import glb_as_gltf, obj_with_normals

RENDERER = "twin_vtk"
# Drake's camera frame C (+z forward, +x right, +y down) in a robot body frame B (+x forward, +z up).
R_BC_LEVEL = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
# The plant's discrete step: 100 Hz, ten times the robots' loop bandwidth (plant/fleet_control.py, OMEGA)
PLANT_TIME_STEP = 0.01  # s
# Meshcat's publish period while a Simulator advances (the recording, replay.html, keeps each publish)
PUBLISH_PERIOD = 0.1  # s
ROBOT_MODELS = {"ground": "package://twin_models/robots/ground_robot.sdf",
                "aerial": "package://twin_models/robots/aerial_robot.sdf"}


def render_cameras(camera: Camera, *, max_width: int | None = None) -> tuple[ColorRenderCamera, DepthRenderCamera]:
    """Drake render cameras with the intrinsics of `camera` (focal length in pixels = f / u)."""
    width, height = camera.image_size()
    scale = 1.0 if max_width is None or width <= max_width else max_width / width
    w, h = max(2, round(width * scale)), max(2, round(height * scale))
    fx = camera.focal / camera.pixel_size[0] * w / width
    fy = camera.focal / camera.pixel_size[1] * h / height
    info = CameraInfo(w, h, fx, fy, w / 2 - 0.5, h / 2 - 0.5)
    near, far = camera.range
    near_clip = max(0.01, 0.5 * near) if near > 0 else 0.01
    far_clip = far if math.isfinite(far) else 100.0
    core = RenderCameraCore(RENDERER, info, ClippingRange(near_clip, far_clip * 1.01), RigidTransform())
    depth_near = near if near > near_clip else near_clip * 1.0001
    return ColorRenderCamera(core, False), DepthRenderCamera(core, DepthRange(depth_near, far_clip))


def camera_pose_in_body(robot) -> RigidTransform:
    """X_BC of a robot's camera: at its height, forward of the body, pitched up by camera_tilt_deg and turned
    about its optical axis by camera_roll_deg (90: portrait)."""
    tilt = math.radians(robot.camera_tilt_deg)
    R_BC = (RotationMatrix(RollPitchYaw(0.0, -tilt, 0.0)) @ R_BC_LEVEL
            @ RotationMatrix.MakeZRotation(math.radians(robot.camera_roll_deg)))
    z = robot.camera_height if robot.type == "ground" else -abs(robot.camera_height)
    return RigidTransform(R_BC, [0.12 if robot.type == "ground" else 0.1, 0.0, z])


@dataclass
class Robot:
    """One robot of the fleet as built in the plant."""

    name: str
    spec: object  # the RobotSpec it came from
    body: object
    sensor: RgbdSensor
    X_BC: RigidTransform
    camera: Camera

    @property
    def type(self) -> str:
        return self.spec.type

    @property
    def radius(self) -> float:
        return ROBOT_RADIUS[self.spec.type]


@dataclass
class Twin:
    """The built diagram and handles to its parts."""

    diagram: object
    plant: object
    scene_graph: object
    robots: list[Robot]
    environment_instances: list = field(default_factory=list)
    meshcat: object = None
    visualizer: object = None  # the MeshcatVisualizer, when built with Meshcat (its recordings: replay.html)
    controller: object = None  # the fleet's FleetController (plant/fleet_control.py)

    def robot(self, name: str) -> Robot:
        return next(r for r in self.robots if r.name == name)


def _resolve(file: str, scenario_path: str) -> str:
    if file.startswith("package://"):
        return file
    p = Path(file)
    if not p.is_absolute():
        p = Path(scenario_path).parent / p
    return str(p)


def _add_environment(plant, parser, scenario, file) -> list:
    """Every model and box of the scenario, welded to the world."""
    instances = []
    world = plant.world_body()
    for i, m in enumerate(scenario.environment.models):
        key = f"environment.models[{i}].file"
        url = _resolve(m.file, scenario.source_path)
        X_WM = RigidTransform(RollPitchYaw(np.radians(m.rpy_deg)), m.xyz)
        if url.startswith("package://"):
            try:
                path = parser.package_map().ResolveUrl(url)
            except Exception:
                raise ConfigError(file, key, f"cannot resolve {m.file}") from None
        else:
            path = url
        if not Path(path).exists():
            raise ConfigError(file, key, f"no such file: {path}")
        suffix = Path(path).suffix.lower()
        if suffix in (".obj", ".gltf", ".glb"):
            # A scene mesh is seen (perception) but gets no proximity geometry: Drake would collide with its
            # convex hull, which fills a whole room. Robots keep clear of it by rays (plant/clearance.py).
            # Drake renders glTF itself (materials included); visibility reads its triangles through trimesh.
            shape = {".obj": obj_with_normals, ".glb": glb_as_gltf}.get(suffix, Mesh)(path, m.scale)
            name = m.name or Path(path).stem
            try:
                plant.RegisterVisualGeometry(world, X_WM, shape, f"{name}_visual", np.array(m.rgba))
            except Exception as e:
                raise ConfigError(file, key, f"{Path(path).name}: {str(e).splitlines()[0]}") from None
            continue
        try:
            added = parser.AddModels(path)
        except Exception as e:
            raise ConfigError(file, key, f"{Path(path).name}: {str(e).splitlines()[0]}") from None
        for inst in added:
            bodies = plant.GetBodyIndices(inst)
            base = plant.get_body(bodies[0])
            if not plant.GetJointIndices(inst):  # a <static> model is already welded where its file says
                plant.WeldFrames(plant.world_frame(), base.body_frame(), X_WM)
            instances.append(inst)
    for i, b in enumerate(scenario.environment.boxes):
        X_WB = RigidTransform(RollPitchYaw(np.radians(b.rpy_deg)), b.xyz)
        shape = Box(*b.size)
        plant.RegisterVisualGeometry(world, X_WB, shape, f"{b.name}_{i}_visual", np.array(b.rgba))
        plant.RegisterCollisionGeometry(world, X_WB, shape, f"{b.name}_{i}_collision", CoulombFriction(0.6, 0.5))
    return instances


def _add_robot(plant, parser, spec, name: str):
    """A robot model with its joints: PlanarJoint (x, y, yaw) for ground, prismatic x, y, z + yaw for aerial."""
    (inst,) = parser.AddModels(url=ROBOT_MODELS[spec.type])
    plant.RenameModelInstance(inst, name)
    body = plant.get_body(plant.GetBodyIndices(inst)[0])
    if spec.type == "ground":
        plant.AddJoint(PlanarJoint(f"{name}_planar", plant.world_frame(), body.body_frame()))
    else:
        light = SpatialInertia(1e-3, np.zeros(3), UnitInertia.SolidSphere(0.01))
        parent = plant.world_frame()
        for axis_name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0]), ("z", [0, 0, 1])):
            link = plant.AddRigidBody(f"{name}_link_{axis_name}", inst, light)
            plant.AddJoint(PrismaticJoint(f"{name}_{axis_name}", parent, link.body_frame(), axis))
            parent = link.body_frame()
        plant.AddJoint(RevoluteJoint(f"{name}_yaw", parent, body.body_frame(), [0, 0, 1]))
    return body


def robot_names(scenario) -> list[tuple[str, object]]:
    """(name, RobotSpec) for every robot of the fleet, named ground_0, ground_1, aerial_0, ..."""
    out, counts = [], {}
    for spec in scenario.fleet:
        for _ in range(spec.count):
            k = counts.get(spec.type, 0)
            counts[spec.type] = k + 1
            out.append((f"{spec.type}_{k}", spec))
    return out


def build_twin(scenario, *, meshcat=None, file=None, sensor_max_width: int | None = None) -> Twin:
    """The whole scenario as one diagram. `file` names the scenario in errors."""
    file = file or scenario.source_path
    builder = DiagramBuilder()
    # 1. plant and scene graph (discrete, for the simulated fleet)
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=PLANT_TIME_STEP)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    # 2. environment
    env = _add_environment(plant, parser, scenario, file)
    # 3. robots
    bodies = [(name, spec, _add_robot(plant, parser, spec, name)) for name, spec in robot_names(scenario)]
    plant.Finalize()
    # 4. the fleet's controller, on the plant's state; the robots pass through geometry (no contact forces):
    # the exact collision check (plant/clearance.py) counts what a real robot would have hit
    kinds = {name: spec.type for name, spec, _ in bodies}
    controller = builder.AddSystem(FleetController(plant, list(kinds.items()), tracking_limits(scenario.mission, kinds)))
    controller.set_name("fleet_controller")
    builder.Connect(plant.get_state_output_port(), controller.get_input_port(0))
    builder.Connect(controller.get_output_port(0), plant.get_applied_generalized_force_input_port())
    _exclude_robot_contact(plant, scene_graph, [name for name, _, _ in bodies])
    # 5. renderer: a world "sun" and a dim headlight (VTK's default headlight alone leaves grazing floors black)
    lights = [LightParameter(type="directional", frame="world", direction=[0.3, 0.2, -1.0], intensity=0.9),
              LightParameter(type="directional", frame="camera", direction=[0, 0, 1], intensity=0.4)]
    scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams(lights=lights)))
    # 6. one RgbdSensor per robot, on its body
    robots = []
    for name, spec, body in bodies:
        camera = camera_from_spec(spec.camera)
        color, depth = render_cameras(camera, max_width=sensor_max_width)
        X_BC = camera_pose_in_body(spec)
        sensor = builder.AddSystem(RgbdSensor(plant.GetBodyFrameIdOrThrow(body.index()), X_BC, color, depth))
        sensor.set_name(f"{name}_camera")
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        builder.ExportOutput(sensor.color_image_output_port(), f"{name}_rgb")
        builder.ExportOutput(sensor.depth_image_32F_output_port(), f"{name}_depth")
        robots.append(Robot(name, spec, body, sensor, X_BC, camera))
    # 7. visualisation, only when asked
    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                                    MeshcatVisualizerParams(publish_period=PUBLISH_PERIOD))
    diagram = builder.Build()
    return Twin(diagram, plant, scene_graph, robots, env, meshcat, visualizer, controller)


def _exclude_robot_contact(plant, scene_graph, names) -> None:
    """No contact between a robot's geometry and anything (the robots are driven, not pushed)."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
    inspector = scene_graph.model_inspector()
    robot = GeometrySet([g for name in names for i in plant.GetBodyIndices(plant.GetModelInstanceByName(name))
                         for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(plant.get_body(i).index()))])
    everything = GeometrySet(inspector.GetAllGeometryIds())
    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeBetween(robot, everything))


def set_robot_pose(twin: Twin, plant_context, robot: Robot, params) -> None:
    """Ground: (x, y, yaw); aerial: (x, y, z, yaw); yaw in radians."""
    plant = twin.plant
    if robot.type == "ground":
        x, y, yaw = params
        plant.GetJointByName(f"{robot.name}_planar").set_pose(plant_context, [x, y], yaw)
    else:
        x, y, z, yaw = params
        for axis, v in (("x", x), ("y", y), ("z", z)):
            plant.GetJointByName(f"{robot.name}_{axis}").set_translation(plant_context, v)
        plant.GetJointByName(f"{robot.name}_yaw").set_angle(plant_context, yaw)


PARKED = {"ground": (1e3, 1e3, 0.0), "aerial": (1e3, 1e3, -50.0, 0.0)}  # far outside any scene


def pose_robots(twin: Twin, context, poses: dict) -> None:
    """Set every robot's parameters in the diagram `context`; robots without a pose are parked out of the scene."""
    pc = twin.plant.GetMyMutableContextFromRoot(context)
    for r in twin.robots:
        params = poses.get(r.name)
        set_robot_pose(twin, pc, r, PARKED[r.type] if params is None else params)


def robot_frame_ids(twin: Twin) -> set:
    """The geometry frames of every body of every robot (the parts of the scene that are not environment)."""
    plant = twin.plant
    return {plant.GetBodyFrameIdOrThrow(plant.get_body(i).index()) for r in twin.robots
            for i in plant.GetBodyIndices(plant.GetModelInstanceByName(r.name))}
