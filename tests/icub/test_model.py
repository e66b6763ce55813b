"""ocra_icub.load_model: variants, limits, soles, home posture."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_icub import ICUB_TORQUE_LIMITS, SOLE_CORNERS, load_model
from ocra_utils import UnknownNameError


def test_other_variant_and_fixed_base():
    model = load_model("iCubGazeboV2_7", floating_base=False)
    assert not model.floating_base and model.nv == model.na == 32
    assert np.all(model.tau_max < 100)
    model.update(model.home, np.zeros(model.nv))


def test_unknown_variant_lists_known_ones():
    with pytest.raises(UnknownNameError, match="iCubGazeboV2_5"):
        load_model("iCubGazeboV25")


def test_torque_limit_overrides():
    model = load_model(torque_limits={"r_elbow": 12.0})
    assert model.tau_max[model.joint_index("r_elbow")] == 12.0
    assert model.tau_max[model.joint_index("l_elbow")] == ICUB_TORQUE_LIMITS["l_elbow"]


def test_sole_corners_lie_on_the_ground_at_home():
    model = load_model()
    model.update(model.home, np.zeros(model.nv))
    for sole, corners in SOLE_CORNERS.items():
        world = model.position(sole) + corners @ model.rotation(sole).T
        np.testing.assert_allclose(world[:, 2], 0.0, atol=1e-4)
    # left foot on the left (+y) when facing +x
    assert model.position("l_sole")[1] > 0 > model.position("r_sole")[1]
