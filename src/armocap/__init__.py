"""armocap: Apple ARKit body tracking (91-joint skeleton) to correct motion data.

The pipeline, each stage a plain function::

    take = load("capture.take.json")          # Take: the capture as recorded
    motion = take_to_motion(take, ConvertOptions(root="start"))   # Motion
    write_bvh(motion, "capture.bvh", rotation_order="ZXY", units="m")

or in one call: ``convert_file("capture.take.json", "capture.bvh")``.
"""

from .api import convert_file, info, write_sample
from .convert import ConvertOptions, take_to_motion
from .errors import ArmocapError
from .io.bvh import read_bvh, write_bvh
from .io.formats import load, save_take
from .motion import Motion
from .sample import sample_take
from .skeleton import Skeleton, forward_kinematics
from .take import Take

__version__ = "0.1.0"
__all__ = [
    "ArmocapError", "ConvertOptions", "Motion", "Skeleton", "Take", "convert_file", "forward_kinematics",
    "info", "load", "read_bvh", "sample_take", "save_take", "take_to_motion", "write_bvh", "write_sample",
]
