"""ocra_icub: iCub for OCRA-Python (model, and in time the MuJoCo scene, server and clients)."""

from .model import (
    DEFAULT_VARIANT,
    HOME_JOINTS,
    ICUB_TORQUE_LIMITS,
    SOLE_CORNERS,
    SOLE_FRAMES,
    home_configuration,
    load_model,
    urdf_path,
)

__all__ = [
    "DEFAULT_VARIANT",
    "HOME_JOINTS",
    "ICUB_TORQUE_LIMITS",
    "SOLE_CORNERS",
    "SOLE_FRAMES",
    "home_configuration",
    "load_model",
    "urdf_path",
]
