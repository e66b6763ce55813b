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


@pytest.mark.parametrize("variant, offset", [
    ("iCubGazeboV2_5", 0.0105), ("iCubGazeboV2_7", 0.0105), ("iCubGazeboV2_5_KIT_007", 0.0),
])
def test_sole_frames_lie_on_the_bottom_of_the_urdf_foot_boxes(variant, offset):
    """The corrected sole frames (moved by the offset measured in each URDF: 10.5 mm for the
    Gazebo V2 models, 0 where the URDF is consistent) are on the collision boxes' bottom
    faces, and the corners are those boxes' footprints."""
    import pinocchio as pin
    from lxml import etree

    from ocra_icub import SOLE_OFFSET

    model = load_model(variant)
    assert model.sole_offsets == pytest.approx({"l_sole": offset, "r_sole": offset}, abs=1e-6)
    if variant.endswith("KIT_007"):
        return  # its feet are tilted in the URDF (the box compensates): offset only
    urdf = etree.parse(model.urdf_path)
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, model.home)
    for sole, foot in (("l_sole", "l_foot"), ("r_sole", "r_foot")):
        col = urdf.find(f"link[@name='{foot}']/collision")
        center = np.array(col.find("origin").get("xyz").split(), dtype=float)
        size = np.array(col.find("geometry/box").get("size").split(), dtype=float)
        foot_in_sole = data.oMf[model.frame_id(sole)].actInv(data.oMf[model.frame_id(foot)])
        c = foot_in_sole.act(center)
        axis_z = foot_in_sole.rotation[:, 2]  # the foot's z axis is the sole's -z
        np.testing.assert_allclose(axis_z, (0, 0, -1), atol=1e-12)
        assert c[2] - size[2] / 2 == pytest.approx(0.0, abs=1e-12)
        corners = model.contact_surfaces[sole].corners
        np.testing.assert_allclose(corners.max(axis=0)[:2] - corners.min(axis=0)[:2], size[:2])
        np.testing.assert_allclose(0.5 * (corners.max(axis=0) + corners.min(axis=0))[:2], c[:2],
                                   atol=1e-12)
    assert abs(SOLE_OFFSET - 0.0105) < 1e-15  # the documented value, for iCubGazeboV2_5


def test_contact_surfaces_are_part_of_the_model():
    from ocra_utils import InvalidValueError, ShapeError, UnknownFrameError

    model = load_model()
    assert set(model.contact_surfaces) == {"l_sole", "r_sole"}
    assert model.sole_frames == ("l_sole", "r_sole")
    np.testing.assert_array_equal(model.sole_corners["r_sole"], SOLE_CORNERS["r_sole"])
    assert model.contact_corners("l_sole") is model.contact_surfaces["l_sole"].corners
    assert model.contact_corners("r_hand") is None
    palm = model.add_contact_surface("palm", "r_hand", [[0.01, 0.0, 0.0]], kind="hand")
    assert palm.kind == "hand" and model.sole_frames == ("l_sole", "r_sole")
    with pytest.raises(ValueError):
        palm.corners[0, 0] = 1.0  # read-only
    with pytest.raises(UnknownFrameError):
        model.add_contact_surface("x", "r_handd", [[0, 0, 0]])
    with pytest.raises(ShapeError):
        model.add_contact_surface("x", "r_hand", [0, 0, 0])
    with pytest.raises(InvalidValueError, match="z = 0"):
        model.add_contact_surface("x", "r_hand", [[0, 0, 0.1]])
