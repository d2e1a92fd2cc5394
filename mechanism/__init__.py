"""mechanism: the dragline front end after Demirel and Frimpong ("Dragline dynamic modelling for
efficient excavation"): vector-loop kinematics (Eqs. 2-6, 10), Newton-Euler dynamics of the hoist
rope, rigging+bucket and drag rope as one sparse system (Eqs. 7-9), boom statics, winch drives.

World frame (the DEM's in coupled runs): x horizontal toward the bucket, y up, origin on the ground
plane directly below the boom-foot pin; SI units, radians. F_ij = force link i exerts on link j.
Knows nothing of Taichi: the bucket's pose goes out as a `Pose`, the load on it comes in as a
`Wrench` (both in `mechanism.rigid`).
"""
from .dynamics import boom_statics, energy
from .loads import McKyesResult, mckyes_cutting_force, rankine_passive_force
from .model import ConfigError, FrontEndModel, load_model, model_from_dict, physical_variant, replace_cfg
from .motors import REGISTRY as MOTOR_MODELS
from .physical import (PHYSICAL_COLUMNS, PhysicalModel, PhysicalState, load_physical_model,
                       physical_model_from_dict)
from .rigid import ZERO_WRENCH, Pose, Wrench, rotate
from .stepper import COLUMNS, FORCE_COLUMNS, BucketPose, FrontEndState, Stepper

__all__ = [
    "BucketPose", "COLUMNS", "ConfigError", "FORCE_COLUMNS", "FrontEndModel", "FrontEndState",
    "MOTOR_MODELS", "McKyesResult", "PHYSICAL_COLUMNS", "PhysicalModel", "PhysicalState", "Pose", "Stepper",
    "Wrench", "ZERO_WRENCH", "boom_statics", "energy", "load_model", "load_physical_model",
    "mckyes_cutting_force", "model_from_dict", "physical_model_from_dict", "physical_variant",
    "rankine_passive_force", "replace_cfg", "rotate",
]
