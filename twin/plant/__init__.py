"""The Drake diagram (MultibodyPlant + SceneGraph, environment, robots, RgbdSensors, the fleet's controller), the
robots' bodies and the exact collision checks (coal)."""
