"""magfree: magnetometer-free tracking of hinge joints with two inertial sensors.

The method is Lehmann, Laidig, Seel (2020), "Magnetometer-free motion tracking of
one-dimensional joints by exploiting kinematic constraints": the hinge constraint fixes the
heading offset between the two sensors' 6D reference frames.

>>> import magfree
>>> r = magfree.track(gyr1, acc1, gyr2, acc2, rate=100.0, axis1=(1, 0, 0), axis2=(1, 0, 0))
>>> r.quat_rel, r.joint_angle, r.heading_offset, r.rating  # doctest: +SKIP
"""

from . import quat
from .evaluation import evaluate, sync
from .evaluation.sync import TruthOffset, estimate_truth_offset
from .inputs.quality import MagfreeWarning
from .settings import Settings
from .stages import joint
from .stages.axes import HingeAxes, estimate_hinge_axes
from .stages.axis_settings import AxisSettings
from .stages.fusion import FusionSettings
from .tracking.online import HingeTracker
from .tracking.results import StreamChunk, TrackResult
from .tracking.track import track

__version__ = "0.1.0"

__all__ = [
    "AxisSettings",
    "FusionSettings",
    "HingeAxes",
    "HingeTracker",
    "MagfreeWarning",
    "Settings",
    "StreamChunk",
    "TrackResult",
    "TruthOffset",
    "__version__",
    "estimate_hinge_axes",
    "estimate_truth_offset",
    "evaluate",
    "joint",
    "quat",
    "sync",
    "track",
]
