"""Robot descriptions: the committed URDFs, the generated variants, joints, limits and transmissions."""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from ernie_rws.cli import main as cli_main
from ernie_rws.model import build_model
from ernie_rws.robot import (
    BASE_URDF,
    ROBOTS_DIR,
    WHEEL_JOINT,
    Actuator,
    load_description,
    robot_description,
    robot_urdf,
)

COMMITTED_RWS = ROBOTS_DIR / "ernie_rws.urdf"
LIMB_JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
RPM = 2.0 * math.pi / 60.0  # [rad/s] per rpm
# every variant the studies use (PROBLEM.md): the base biped, wheels of 1 to 10 kg, point masses
VARIANTS = [("base", 10.0), ("wheel", 1.0), ("wheel", 2.5), ("wheel", 5.0), ("wheel", 10.0),
            ("point-mass", 0.0), ("point-mass", 2.5), ("point-mass", 10.0)]


def _joint(description, name):
    return next(j for j in description.urdf.robot.joints if j.name == name)


def test_committed_rws_urdf_equals_generator():
    """robots/ernie_rws.urdf is exactly what robot_urdf('wheel', 10.0) generates from ernie.urdf."""
    assert COMMITTED_RWS.read_text() == robot_urdf("wheel", 10.0)


def test_base_variant_is_the_committed_base_urdf():
    """robot_urdf('base') is robots/ernie.urdf unchanged."""
    assert robot_urdf("base") == BASE_URDF.read_text()


@pytest.mark.parametrize("kind, mass", VARIANTS)
def test_generated_variants_load_without_warning(kind, mass, caplog, capfd):
    """Every generated variant passes validation, yourdfpy and Pinocchio with no warning of any kind."""
    with warnings.catch_warnings(record=True) as caught, caplog.at_level(logging.DEBUG):
        warnings.simplefilter("always")
        description = robot_description(kind, mass)
        robot = build_model(description)
    assert [str(w.message) for w in caught] == []
    assert [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING] == []
    out, err = capfd.readouterr()
    assert err == ""  # Pinocchio's C++ URDF parser reports problems on stderr
    assert robot.model.nv == (8 if kind == "wheel" else 7)


def test_wheel_joint_is_continuous_on_the_hip_axis():
    """The wheel turns freely (continuous joint) about +y through the torso frame origin, i.e. the hip axis."""
    description = load_description(COMMITTED_RWS)
    joint = _joint(description, WHEEL_JOINT)
    assert joint.type == "continuous"
    assert (joint.parent, joint.child) == ("torso", "wheel")
    np.testing.assert_array_equal(joint.origin, np.eye(4))
    np.testing.assert_array_equal(joint.axis, [0.0, 1.0, 0.0])
    # the hips sit at the torso frame origin as well: the wheel is on the hip axis
    for hip in ("left_hip", "right_hip"):
        np.testing.assert_array_equal(_joint(description, hip).origin, np.eye(4))
    # Pinocchio sees the same: an unbounded revolute about y, placed at the base joint's frame
    model = build_model(description).model
    jid = model.getJointId(WHEEL_JOINT)
    assert model.joints[jid].shortname() == "JointModelRUBY"
    assert model.names[model.parents[jid]] == "base"
    assert model.jointPlacements[jid].isApprox(pin.SE3.Identity(), 0.0)


def test_wheel_reduction_is_45_5_from_the_transmission():
    """The wheel motor's gear reduction, 45.5:1 (half the limb reduction), is read from its <transmission>."""
    root = etree.fromstring(COMMITTED_RWS.read_bytes())
    reductions = {tr.find("joint").get("name"): tr.find("actuator/mechanicalReduction").text for tr in root.findall("transmission")}
    assert reductions[WHEEL_JOINT] == "45.5"
    description = load_description(COMMITTED_RWS)
    assert Actuator(WHEEL_JOINT, 45.5) in description.actuators
    robot = build_model(description)
    assert robot.reductions[robot.actuator_names.index("wheel")] == 45.5


@pytest.mark.parametrize("kind", ["base", "wheel", "point-mass"])
def test_limb_reductions_are_91(kind):
    """Each of the four limb motors has a 91:1 gearhead (Table I), in every variant."""
    description = robot_description(kind, 10.0)
    limb = {a.joint: a.reduction for a in description.actuators if a.joint != WHEEL_JOINT}
    assert limb == {name: 91.0 for name in LIMB_JOINTS}
    robot = build_model(description)
    assert robot.actuator_names == LIMB_JOINTS + (("wheel",) if kind == "wheel" else ())


def test_point_mass_adds_no_motor():
    """The point-mass baseline has no fifth motor and no extra degree of freedom."""
    robot = build_model(kind="point-mass", mass=10.0)
    assert robot.nu == 4 and robot.nv == 7 and robot.B.shape == (7, 4)


@pytest.mark.parametrize("source", [BASE_URDF, COMMITTED_RWS], ids=["base", "rws"])
def test_limb_limits_are_40_Nm_and_120_rpm(source):
    """Hip and knee motors are limited to 40 N m and 120 rpm (Table I), in the URDF and in Pinocchio."""
    description = load_description(source)
    model = build_model(description).model
    for name in LIMB_JOINTS:
        limit = _joint(description, name).limit
        assert limit.effort == 40.0
        assert limit.velocity == pytest.approx(120 * RPM, abs=1e-10)  # written with 10 decimals
        jid = model.getJointId(name)
        iv = model.joints[jid].idx_v
        assert model.effortLimit[iv] == 40.0
        assert model.velocityLimit[iv] == pytest.approx(120 * RPM, abs=1e-10)


def test_wheel_limits_are_20_Nm_and_240_rpm():
    """The wheel motor is limited to 20 N m and 240 rpm relative to the torso."""
    description = load_description(COMMITTED_RWS)
    limit = _joint(description, WHEEL_JOINT).limit
    assert limit.effort == 20.0
    assert limit.velocity == pytest.approx(240 * RPM, rel=1e-15)
    model = build_model(description).model
    iv = model.joints[model.getJointId(WHEEL_JOINT)].idx_v
    assert model.effortLimit[iv] == 20.0
    assert model.velocityLimit[iv] == pytest.approx(240 * RPM, rel=1e-15)


@pytest.mark.parametrize("source", [BASE_URDF, COMMITTED_RWS], ids=["base", "rws"])
def test_knee_hardstop_is_the_lower_limit_zero(source):
    """Each knee's lower position limit is 0: the hardstop sits at zero flexion, flexion is positive."""
    description = load_description(source)
    model = build_model(description).model
    for leg in ("left", "right"):
        limit = _joint(description, f"{leg}_knee").limit
        assert limit.lower == 0.0 and limit.upper > 0.0
        iq = model.joints[model.getJointId(f"{leg}_knee")].idx_q
        assert model.lowerPositionLimit[iq] == 0.0


def test_cli_writes_the_committed_rws_urdf(tmp_path, capsys):
    """`ernie-rws urdf --wheel-mass 10 -o out.urdf` writes a file equal to robots/ernie_rws.urdf."""
    out = tmp_path / "out.urdf"
    assert cli_main(["urdf", "--wheel-mass", "10", "-o", str(out)]) == 0
    assert out.read_text() == COMMITTED_RWS.read_text()
    assert str(out) in capsys.readouterr().out


_READ_VARIANT = """
import hashlib, sys
from ernie_rws.robot import robot_description, robot_urdf
text = robot_urdf("wheel", 7.5, 0.12)
assert robot_description("wheel", 7.5, 0.12).has_wheel
print("yourdfpy" in sys.modules, hashlib.sha256(text.encode()).hexdigest())
"""


def test_a_cached_variant_is_read_without_importing_yourdfpy(tmp_path):
    """The first process edits the variant with yourdfpy and caches its text; the next reads the cache and
    never imports yourdfpy (1-2 s of a one-off command's start); another mass is another file."""
    env = {**os.environ, "ERNIE_RWS_CACHE": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", _READ_VARIANT], env=env, capture_output=True, text=True, check=True).stdout.split()
            for _ in range(2)]
    assert runs[0][0] == "True" and runs[1][0] == "False"
    assert runs[0][1] == runs[1][1]
    assert len(list((tmp_path / "urdf").glob("wheel_*.urdf"))) == 1
    from ernie_rws.robot import variant_cache_path

    assert variant_cache_path("wheel", 7.5, 0.12) != variant_cache_path("wheel", 7.6, 0.12)
