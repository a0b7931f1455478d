"""navservo: provably convergent image-based visual servoing as a navigation problem.

Cowan & Koditschek, "Planar Image Based Visual Servoing as a Navigation Problem".
The runtime needs only numpy and the compiled extension built from generated/;
the symbolic side lives in navservo.derive.

    import navservo as nv
    cam = nv.Camera(focal_length=1.0, half_angle=np.pi / 4)
    edge = nv.Edge(features=(-0.5, 0.0, 0.5))
    ctrl = nv.EdgeController(cam, edge, goal=(0.0, 0.0, 3.0))
    ctrl.u(q)  # the law u = -gain M grad phi (M = G^-1, the image metric; metric="identity": eq. 17)
"""

from . import _ext, se3, sphere_image, unicycle
from ._checks import ParameterError
from .controller import BLOWUPS, EdgeController
from .geometry import Camera, Edge, pose_from_image, sense
from .hybrid import HybridController, Polygon, Preparation
from .image_servo import ImageServo
from .se3 import PinholeCamera, SE3Controller, SphereTarget
from .simulate import MonteCarlo, Trajectory, monte_carlo, simulate

__version__: str = _ext.VERSION   # the C library's (servo.h): the one statement of it
__all__ = ["Camera", "Edge", "EdgeController", "BLOWUPS", "sense", "pose_from_image",
           "simulate", "monte_carlo", "Trajectory", "MonteCarlo", "Polygon", "HybridController", "Preparation",
           "ImageServo", "ParameterError", "unicycle", "PinholeCamera", "SphereTarget", "SE3Controller", "se3",
           "sphere_image"]
