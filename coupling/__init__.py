"""coupling: the DEM bed (``taichi_dem``) and the dragline front end (``mechanism``) run together.

Every DEM substep the front end gives the bucket pose (``mechanism.Stepper.bucket_pose``), the DEM
moves the bucket through the discs as a kinematic body, and the wrench of all contacts on it goes
back to the front end as ``mechanism.Wrench`` (about the bucket-frame origin).  2-D convention:
the DEM disc thickness is the bucket's inside width, so every force is in newtons for the whole
bucket.  World frame = the mechanism's: x horizontal toward the bucket, y up, SI units.

Entry point: ``python -m coupling.run CONFIG [--out DIR] [--set k=v] [--quiet] [--gif] [--resume]``
(``coupling.run.main(argv) -> int``).  Nothing here imports Taichi at import time.
"""
from coupling.core.bucket import BucketGeometry, default_bucket, payload, points_in_polygon
from coupling.core.config import ConfigError, CouplingConfig, load_config, validate
from coupling.core.adapters import BucketBody, ConstantWrenchDem, FrontEnd, ScriptedMechanism
from coupling.core.ports import BucketWrench
from coupling.core.loop import CoupledLoop
from mechanism import Pose
from coupling.io.recorder import Recorder

__all__ = ["BucketBody", "BucketGeometry", "BucketWrench", "ConfigError", "ConstantWrenchDem",
           "CoupledLoop", "CouplingConfig", "FrontEnd", "Pose", "Recorder", "ScriptedMechanism",
           "default_bucket", "load_config", "payload", "points_in_polygon", "validate"]
