"""Reading URDF files: what is supported, and what is refused with a message naming what to fix.

The reference for the supported readings is the same arm written by hand as a
:class:`plant.SerialChain` (fixed joints merged by hand, parallel-axis theorem) or as a planar
:class:`plant.Manipulator` derived from its Lagrangian.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import plant
from plant.errors import ParameterError, UrdfError
from urdf_samples import inertial, joint, link, robot, two_link, write


def test_two_link_arm_reads_as_its_chain(tmp_path):
    chain = plant.from_urdf(write(tmp_path, two_link()))
    assert [j.name for j in chain.joints] == ["shoulder", "elbow"]
    assert chain.joints[0].translation == (0.0, 0.0, 1.0) and chain.joints[1].translation == (0.0, 0.0, -0.4)
    assert chain.joints[0].axis == (0.0, 1.0, 0.0)
    assert (chain.joints[0].lower, chain.joints[0].upper, chain.joints[0].velocity, chain.joints[0].effort) == \
        (-3.0, 3.0, 2.0, 50.0)
    assert chain.bodies[0].mass == 2.0 and chain.bodies[0].com == (0.0, 0.0, -0.2)
    assert chain.tool.name == "lower"  # default: the child of the last actuated joint
    assert chain.F_c == (0.0, 0.5) and chain.F_v == (0.0, 0.1)  # <dynamics friction= damping=>
    assert chain.tau_max == (50.0, 50.0) and chain.name == "sample"


def test_urdf_arm_in_a_vertical_plane_equals_the_planar_lagrangian(tmp_path, rng):
    """Links hanging along -z turning about y: the planar arm of plant.arm in the x-z plane.

    Planar angles turn the link from -y towards +x about +z; here the link hangs along -z and a
    positive turn about +y swings it towards -x, so q_planar = -q_urdf and tau_planar = -tau_urdf:
    M is the same, C qd + G changes sign.  Tolerance 1e-12: as in test_plant_chain.
    """
    chain = plant.from_urdf(write(tmp_path, two_link()), tool="tip")
    arm = plant.Manipulator([plant.Link(2.0, 0.4, 0.2, 0.03), plant.Link(1.0, 0.3, 0.15, 0.01)], g=9.81)
    ref, model = plant.derive_model(arm), plant.derive_model(chain)
    for _ in range(10):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(model.M(q), ref.M(-q), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(model.G(q), -np.array(ref.G(-q)), rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(np.array(model.C(q, qd)) @ qd, -np.array(ref.C(-q, -qd)) @ -qd,
                                   rtol=1e-12, atol=1e-13)
    assert chain.tool.translation == (0.0, 0.0, -0.3)


def test_fixed_links_are_merged_into_the_moving_body(tmp_path):
    """A 0.5 kg point on a fixed joint 0.1 m beyond the lower link: parallel-axis by hand."""
    text = two_link(link("camera", inertial(0.5, "0 0 0", 0.0, 0.0, 0.0)),
                    joint("camera_mount", "lower", "camera", "fixed", xyz="0.1 0 -0.15"))
    chain = plant.from_urdf(write(tmp_path, text), tool="tip")
    body = chain.bodies[1]
    assert body.name == "lower+tip+camera" and body.mass == 1.5
    # the lower link (1 kg at (0, 0, -0.15)) and the camera (0.5 kg at (0.1, 0, -0.15))
    np.testing.assert_allclose(body.com, (0.5 * 0.1 / 1.5, 0.0, -0.15), rtol=1e-15, atol=1e-17)
    d1, d2 = 0.1 / 3, 0.1 * 2 / 3
    expected_I_yy = 0.01 + 1.0 * d1**2 + 0.5 * d2**2
    assert body.inertia[3] == pytest.approx(expected_I_yy, rel=1e-14)
    assert body.inertia[0] == pytest.approx(0.01, rel=1e-14)  # the offset is along x only
    assert any("merges" in note for note in chain.notes)


def test_inertial_origin_rotation_is_applied(tmp_path):
    """An inertial frame turned 90 degrees about z swaps I_xx and I_yy."""
    lower = link("lower", inertial(1.0, "0 0 -0.15", 0.01, 0.02, 0.025, rpy="0 0 1.5707963267948966"))
    chain = plant.from_urdf(write(tmp_path, two_link(link2=lower)))
    xx, xy, xz, yy, yz, zz = chain.bodies[1].inertia
    assert (xx, yy, zz) == pytest.approx((0.02, 0.01, 0.025), rel=1e-12) and abs(xy) < 1e-17


def test_continuous_joint_has_no_position_limits(tmp_path):
    text = two_link(joint2=joint("elbow", "upper", "lower", "continuous", xyz="0 0 -0.4",
                                 limit='<limit lower="-1" upper="1" velocity="3" effort="20"/>'))
    elbow = plant.from_urdf(write(tmp_path, text)).joints[1]
    assert elbow.kind == "revolute" and math.isinf(elbow.lower) and math.isinf(elbow.upper)
    assert (elbow.velocity, elbow.effort) == (3.0, 20.0)


def test_missing_limit_and_missing_inertial_are_read_and_noted(tmp_path):
    text = two_link(link("flange"), joint("wrist", "lower", "flange", "revolute", axis="0 0 1", limit=""),
                    link("hand", inertial(0.3, "0 0 0.05", 0.001, 0.001, 0.001)),
                    joint("hand_mount", "flange", "hand", "fixed"))
    chain = plant.from_urdf(write(tmp_path, text))
    wrist = chain.joints[2]
    assert math.isinf(wrist.effort) and math.isinf(wrist.lower) and chain.tau_max is None
    assert chain.bodies[2].mass == 0.3  # flange massless, hand merged into it
    notes = " ".join(chain.notes)
    assert "'wrist' has no <limit>" in notes and "massless" in notes and "flange" in notes


def test_a_locked_joint_is_merged_at_its_position(tmp_path):
    """Lock the elbow at 90 degrees: the lower link's centre of mass moves to x = +-0.15."""
    chain = plant.from_urdf(write(tmp_path, two_link()), lock={"elbow": math.pi / 2}, tool="tip")
    assert chain.n == 1 and chain.bodies[0].mass == 3.0
    # about +y by +90 degrees, (0, 0, -0.15) goes to (-0.15, 0, 0), 0.4 below the shoulder
    com = (2.0 * np.array([0, 0, -0.2]) + 1.0 * np.array([-0.15, 0, -0.4])) / 3.0
    np.testing.assert_allclose(chain.bodies[0].com, com, atol=1e-15)
    np.testing.assert_allclose(chain.tool.translation, (-0.3, 0, -0.4), atol=1e-15)
    assert any("locked" in note for note in chain.notes)


@pytest.mark.parametrize("extra, message", [
    ((link("cart", inertial()), joint("float", "tip", "cart", "floating")), ["'float'", "floating", "fixed-base"]),
    ((link("cart", inertial()), joint("slide", "tip", "cart", "planar")), ["'slide'", "planar"]),
    ((link("finger", inertial(0.02, "0 0 0", 1e-5, 1e-5, 1e-5)),
      joint("finger", "tip", "finger", "prismatic", axis="1 0 0", extra='<mimic joint="elbow"/>')),
     ["'finger'", "mimics", "lock="]),
    ((link("side", inertial()), joint("side_joint", "upper", "side", axis="1 0 0")),
     ["['side_joint']", "branched", "lock"]),
])
def test_refused_structures_name_the_joint_and_what_to_do(tmp_path, extra, message):
    with pytest.raises(UrdfError) as err:
        plant.from_urdf(write(tmp_path, two_link(*extra)), tool="tip")
    for part in message:
        assert part in str(err.value)


def test_a_branch_can_be_locked_or_avoided_by_the_tool(tmp_path):
    text = two_link(link("side", inertial(0.5, "0 0 0", 1e-3, 1e-3, 1e-3)),
                    joint("side_joint", "upper", "side", axis="1 0 0"))
    path = write(tmp_path, text)
    assert plant.from_urdf(path, lock={"side_joint": 0.0}).n == 2
    assert plant.from_urdf(path, lock={"side_joint": 0.0}).bodies[0].mass == 2.5
    with pytest.raises(UrdfError, match="branched"):
        plant.from_urdf(path, tool="side")  # elbow is then off the path


def test_a_locked_mimic_joint_is_accepted(tmp_path):
    text = two_link(link("finger", inertial(0.02, "0 0 0", 1e-5, 1e-5, 1e-5)),
                    joint("finger", "tip", "finger", "prismatic", axis="1 0 0", extra='<mimic joint="elbow"/>'))
    chain = plant.from_urdf(write(tmp_path, text), lock={"finger": 0.01})
    assert chain.n == 2 and chain.bodies[1].mass == pytest.approx(1.02, rel=1e-15)


@pytest.mark.parametrize("lower, message", [
    (link("lower", inertial(-1.0)), ["'lower'", "mass -1.0"]),
    (link("lower", inertial(1.0, ixx=0.01, iyy=0.01, izz=0.05)), ["'lower'", "triangle"]),
    (link("lower", inertial(1.0, ixx=0.01, iyy=0.01, izz=0.01, ixy=0.05)), ["'lower'", "positive semi-definite"]),
])
def test_non_physical_inertia_is_refused_before_anything_is_built(tmp_path, lower, message):
    with pytest.raises(ParameterError) as err:
        plant.from_urdf(write(tmp_path, two_link(link2=lower)))
    for part in message:
        assert part in str(err.value)


@pytest.mark.parametrize("lower, message", [
    ('<link name="lower"><inertial><origin xyz="0 0 0"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" '
     'izz="1"/></inertial></link>', "without <mass>"),
    ('<link name="lower"><inertial><mass value="1.0"/></inertial></link>', "without <inertia>"),
])
def test_incomplete_inertials_are_refused(tmp_path, lower, message):
    with pytest.raises(UrdfError, match=message):
        plant.from_urdf(write(tmp_path, two_link(link2=lower)))


def test_a_joint_whose_limits_leave_no_range_is_refused(tmp_path):
    text = two_link(joint2=joint("elbow", "upper", "lower", xyz="0 0 -0.4",
                                 limit='<limit lower="0.5" upper="0.5" velocity="2" effort="50"/>'))
    with pytest.raises(UrdfError) as err:
        plant.from_urdf(write(tmp_path, text))
    assert "'elbow'" in str(err.value) and "lock={'elbow': 0.5}" in str(err.value)


def test_a_joint_that_moves_no_mass_is_refused(tmp_path):
    with pytest.raises(UrdfError) as err:
        plant.from_urdf(write(tmp_path, two_link(link2=link("lower"))), tool="tip")
    assert "'elbow' moves no mass" in str(err.value) and "singular" in str(err.value)


def test_bad_files_and_names(tmp_path):
    with pytest.raises(UrdfError, match="does not exist"):
        plant.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(UrdfError, match="well-formed|readable"):
        plant.from_urdf(write(tmp_path, "<robot name='x'><link name='a'>"))
    path = write(tmp_path, two_link())
    with pytest.raises(UrdfError, match="tool link 'hand' is not in the file"):
        plant.from_urdf(path, tool="hand")
    with pytest.raises(UrdfError, match=r"lock names joints \['wrist'\]"):
        plant.from_urdf(path, lock={"wrist": 0.0})
    two_roots = two_link(link("loose", inertial()))
    with pytest.raises(UrdfError, match="2 root links"):
        plant.from_urdf(write(tmp_path, two_roots))
    only_fixed = robot(link("a", inertial()), link("b", inertial()), joint("ab", "a", "b", "fixed"))
    with pytest.raises(UrdfError, match="no actuated"):
        plant.from_urdf(write(tmp_path, only_fixed))


def test_values_pass_through_to_the_chain(tmp_path):
    chain = plant.from_urdf(write(tmp_path, two_link()), payload=0.7, F_c=0.0, name="two")
    assert chain.payload == 0.7 and chain.F_c == (0.0, 0.0) and chain.name == "two"
