"""Robots that ship with the dependencies, for examples and tests.

``example-robot-data`` installs its URDFs under ``<site-packages>/cmeel.prefix/share/
example-robot-data/robots`` (version 6 has no Python loader module). :func:`load_panda`
builds the Franka Panda arm (fixed base, 7 arm joints and 2 finger joints) from there.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ocra_utils import ModelError, UnknownNameError

from .model import RobotModel

__all__ = ["PANDA_HOME", "example_robot_data_dir", "load_panda"]

#: A comfortable Panda posture [rad] (fingers half open) away from joint limits.
PANDA_HOME = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.9, 0.8, 0.02, 0.02])


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data``."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise ModelError(
        "example-robot-data is not installed (expected cmeel.prefix/share/example-robot-data/"
        "robots on sys.path); install it with 'pip install example-robot-data'"
    )


def load_panda(*, variant: str = "panda") -> RobotModel:
    """The Franka Panda as a fixed-base :class:`RobotModel`, with :data:`PANDA_HOME` as home."""
    urdf_dir = example_robot_data_dir() / "panda_description" / "urdf"
    known = sorted(p.stem for p in urdf_dir.glob("*.urdf"))
    if variant not in known:
        raise UnknownNameError(variant, known, "among the Panda URDFs")
    model = RobotModel.from_urdf(urdf_dir / f"{variant}.urdf", floating_base=False,
                                 name="panda", home=PANDA_HOME)
    return model
