"""Camera model, pixel density, NPDE cost, CC (Alg. 1) and the baselines (Sec. III-VI)."""
from .camera import Camera, pixel_density
from .cc import CCConfig, CooperativeCMA
from .cost import Combination, NPDEEvaluator, Region, Sensor
from .stop import StopCriteria

__all__ = ["Camera", "pixel_density", "CCConfig", "CooperativeCMA", "StopCriteria", "Combination",
           "NPDEEvaluator", "Region", "Sensor"]
