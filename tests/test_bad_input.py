"""Bad robot descriptions are refused with an error naming the element, its value and what is allowed.

Each bad URDF is the base URDF with one edit, so that exactly one thing is wrong.
"""

from __future__ import annotations

import ctypes
import os
import sys

import pytest

from ernie_rws.errors import ErnieError, RobotDescriptionError
from ernie_rws.model import build_model
from ernie_rws.robot import BASE_URDF, load_description, robot_urdf

BASE = BASE_URDF.read_text()
HEADER = '<?xml version="1.0"?>'


def edited(old: str, new: str, text: str = BASE) -> str:
    """The base URDF with the first occurrence of ``old`` replaced; fails loudly if ``old`` is absent."""
    assert old in text, f"test edit does not apply: {old!r}"
    return text.replace(old, new, 1)


def removed(start: str, end: str, text: str = BASE) -> str:
    """The base URDF without the element that starts with ``start`` and ends at the first ``end`` after it."""
    i = text.index(start)
    j = text.index(end, i) + len(end)
    return text[:i] + text[j:]


def refused(text, *substrings):
    """Load ``text`` and check the refusal: a RobotDescriptionError whose message holds every substring."""
    with pytest.raises(RobotDescriptionError) as info:
        load_description(text)
    message = str(info.value)
    for s in substrings:
        assert s in message, f"{s!r} not in {message!r}"
    return info.value


def test_the_unedited_base_urdf_loads():
    """The base URDF itself is accepted (so each refusal below is due to its one edit)."""
    assert load_description(BASE).name == "ernie"


def test_errors_belong_to_one_hierarchy():
    """RobotDescriptionError is an ErnieError (and a ValueError) carrying element, value and allowed."""
    assert issubclass(RobotDescriptionError, ErnieError) and issubclass(RobotDescriptionError, ValueError)
    error = refused(edited('<mass value="1.5"/>', '<mass value="-1.5"/>'))
    assert (error.element, error.value) == ("link 'left_thigh' <mass value>", -1.5)
    assert "mass > 0 kg" in error.allowed


def test_malformed_xml_is_refused():
    """A URDF that is not well-formed XML is refused, with the parser's complaint and its line."""
    refused(edited("</robot>", "</robt>"), "URDF XML", "robt", "line", "allowed: well-formed XML")


def test_wrong_root_element_is_refused():
    """A well-formed XML document whose root is not <robot> is refused."""
    refused(edited("<robot name", "<sdf name").replace("</robot>", "</sdf>"), "root element", "'sdf'", "<robot>")


@pytest.mark.parametrize("link", ["torso", "left_thigh", "right_shank"])
def test_missing_link_is_refused(link):
    """A URDF without one of the five bodies is refused, naming the link and listing the required ones."""
    text = removed(f'<link name="{link}">', "</link>")
    refused(text, f"required link '{link}'", "'missing'", "torso", "left_shank", "right_foot")


@pytest.mark.parametrize("joint", ["left_hip", "right_knee"])
def test_missing_joint_is_refused(joint):
    """A URDF without a hip or knee joint is refused, naming the joint and listing the required ones."""
    text = removed(f'<joint name="{joint}"', "</joint>")
    refused(text, f"required joint '{joint}'", "'missing'", "left_foot_joint")


@pytest.mark.parametrize("leg", ["left", "right"])
def test_missing_foot_frame_is_refused(leg):
    """A URDF without a foot link (the contact frame) is refused, naming the foot frame."""
    text = removed(f'<link name="{leg}_foot">', "</link>")
    refused(text, f"required foot frame '{leg}_foot'", "'missing'", f"'{leg}_foot'")


def test_missing_foot_joint_is_refused():
    """A foot link not fixed to the shank by its joint is refused, naming the joint."""
    refused(removed('<joint name="left_foot_joint"', "</joint>"), "required joint 'left_foot_joint'", "'missing'")


def test_moving_foot_joint_is_refused():
    """A foot on a movable joint is no frame: refused, naming the joint, its type and 'fixed'."""
    text = edited('<joint name="left_foot_joint" type="fixed">', '<joint name="left_foot_joint" type="revolute">')
    refused(text, "joint 'left_foot_joint' type", "'revolute'", "'fixed'")


@pytest.mark.parametrize("value", ["0", "-1.5"])
def test_non_positive_mass_is_refused(value):
    """A link of zero or negative mass is refused, naming the link, the mass and the allowed range."""
    refused(edited('<mass value="1.5"/>', f'<mass value="{value}"/>'), "link 'left_thigh' <mass value>",
            f"got {float(value)!r}", "mass > 0 kg")


@pytest.mark.parametrize("edit", [
    ('ixx="0.02" ixy="0"', 'ixx="0.02" ixy="0.05"'),  # symmetric but indefinite: eigenvalues 0.07, 0.02, -0.03
    ('iyy="0.02" iyz="0" izz="0.02"', 'iyy="-0.02" iyz="0" izz="0.02"'),  # a negative principal moment
    ('ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"', 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'),
], ids=["indefinite", "negative", "zero"])
def test_non_positive_definite_inertia_is_refused(edit):
    """An inertia tensor that is not positive definite is refused, naming the link, the tensor and the rule."""
    refused(edited(*edit), "link 'left_thigh' <inertia>", "'ixx'", "'iyy'", "positive-definite inertia")


@pytest.mark.parametrize("old, new, where, value", [
    ('<origin xyz="0 0 -0.36" rpy="0 0 0"/>', '<origin xyz="0 0 nan" rpy="0 0 0"/>', "joint 'left_knee' <origin> attribute 'xyz'", "0 0 nan"),
    ('<origin xyz="0 0 0.14" rpy="0 0 0"/>', '<origin xyz="0 0 0.14" rpy="0 NaN 0"/>', "link 'torso' <origin> attribute 'rpy'", "0 NaN 0"),
    ('<mass value="13.6"/>', '<mass value="nan"/>', "link 'torso' <mass> attribute 'value'", "nan"),
    ('<mass value="1.0"/>', '<mass value="inf"/>', "link 'left_shank' <mass> attribute 'value'", "inf"),
], ids=["joint-origin", "inertial-origin", "mass-nan", "mass-inf"])
def test_nan_is_refused(old, new, where, value):
    """NaN or inf in an origin or a mass is refused, naming the element (and its link or joint) and the value."""
    refused(edited(old, new), where, repr(value), "finite numbers (no NaN or inf)")


def test_bad_gear_reduction_is_refused():
    """A transmission with a non-positive reduction is refused, naming the transmission and the value."""
    text = edited("<mechanicalReduction>91</mechanicalReduction>", "<mechanicalReduction>-91</mechanicalReduction>")
    refused(text, "transmission 'left_hip_transmission' <mechanicalReduction>", "'-91'", "gear reduction > 0")


# --------------------------------------------------------------------------- XML external entities (XXE)

def _with_doctype(doctype: str, body_edit: tuple[str, str] | None = None) -> str:
    text = BASE if body_edit is None else edited(*body_edit)
    return edited(HEADER, HEADER + "\n" + doctype, text)


class _FileWatch:
    """Linux inotify on one file: did anything open or read it? (ctypes, no extra dependency)"""

    IN_ACCESS, IN_OPEN, IN_NONBLOCK = 0x1, 0x20, 0o4000

    def __init__(self, path):
        self.libc = ctypes.CDLL(None, use_errno=True)
        self.fd = self.libc.inotify_init1(self.IN_NONBLOCK)
        assert self.fd >= 0 and self.libc.inotify_add_watch(self.fd, os.fsencode(path), self.IN_ACCESS | self.IN_OPEN) >= 0

    def touched(self) -> bool:
        try:
            return len(os.read(self.fd, 4096)) > 0
        except BlockingIOError:
            return False

    def close(self):
        os.close(self.fd)


@pytest.fixture
def secret(tmp_path):
    path = tmp_path / "secret.txt"
    path.write_text("SECRET-CONTENT-1234")
    if not sys.platform.startswith("linux"):
        yield path, None
        return
    watch = _FileWatch(path)
    yield path, watch
    watch.close()


def test_file_watch_sees_a_read(secret):
    """The inotify watch used below does notice when the file is read (so 'not read' is a real check)."""
    path, watch = secret
    if watch is None:
        pytest.skip("inotify is Linux only")
    path.read_text()
    assert watch.touched()


@pytest.mark.parametrize("kind", ["general", "parameter", "external-dtd"])
def test_external_entity_is_refused_and_not_read(secret, kind):
    """A DOCTYPE that points at a local file (XXE) is refused, and the file is never opened or read."""
    path, watch = secret
    url = path.as_uri()
    if kind == "general":
        text = _with_doctype(f'<!DOCTYPE robot [<!ENTITY xxe SYSTEM "{url}">]>',
                             ("<mechanicalReduction>91<", "<mechanicalReduction>&xxe;<"))
        expected = ("<!DOCTYPE> entities", "['xxe']", "no entity declarations")
    elif kind == "parameter":
        text = _with_doctype(f'<!DOCTYPE robot [<!ENTITY % xxe SYSTEM "{url}"> %xxe;]>')
        expected = ("<!DOCTYPE> entities", "['xxe']", "no entity declarations")
    else:
        text = _with_doctype(f'<!DOCTYPE robot SYSTEM "{url}">')
        expected = ("<!DOCTYPE> external DTD", url, "no external DTD")
    error = refused(text, *expected)
    assert "SECRET-CONTENT" not in str(error)
    if watch is not None:
        assert not watch.touched(), f"{path} was opened while parsing the URDF"


def test_internal_entity_expansion_is_refused():
    """Entity declarations of any kind are refused, so no entity expansion ("billion laughs") can happen."""
    text = _with_doctype('<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>',
                         ('<robot name="ernie">', '<robot name="ernie"><!-- &b; -->'))
    refused(text, "<!DOCTYPE> entities", "'a'", "'b'", "no entity declarations")


def test_external_entity_in_a_file_is_refused(secret, tmp_path):
    """The same refusal when the URDF is given as a path, and a bad file is never handed to Pinocchio."""
    path, watch = secret
    urdf = tmp_path / "evil.urdf"
    urdf.write_text(_with_doctype(f'<!DOCTYPE robot [<!ENTITY xxe SYSTEM "{path.as_uri()}">]>',
                                  ("<mechanicalReduction>91<", "<mechanicalReduction>&xxe;<")))
    with pytest.raises(RobotDescriptionError, match="entities"):
        build_model(urdf)
    if watch is not None:
        assert not watch.touched()


# --------------------------------------------------------------------------- variants

@pytest.mark.parametrize("kind", ["wheel", "point-mass"])
@pytest.mark.parametrize("mass", [-1.0, float("nan"), float("inf")])
def test_variant_with_bad_mass_is_refused(kind, mass):
    """A wheel or point mass that is negative or not finite is refused, naming the mass and the allowed range."""
    with pytest.raises(RobotDescriptionError) as info:
        robot_urdf(kind, mass)
    message = str(info.value)
    assert "added mass [kg]" in message and f"got {mass!r}" in message and "finite mass >= 0 kg" in message


@pytest.mark.parametrize("radius", [-0.1, float("nan")])
def test_wheel_with_bad_radius_is_refused(radius):
    """A wheel of negative or NaN radius is refused, naming the radius and the allowed range."""
    with pytest.raises(RobotDescriptionError) as info:
        robot_urdf("wheel", 10.0, radius)
    message = str(info.value)
    assert "wheel radius [m]" in message and f"got {radius!r}" in message and "radius > 0 m" in message


@pytest.mark.parametrize("mass, radius", [(0.0, 0.1), (10.0, 0.0)])
def test_wheel_without_inertia_is_refused(mass, radius):
    """A wheel of zero mass or zero radius is no wheel: refused, pointing to the point-mass variant."""
    with pytest.raises(RobotDescriptionError) as info:
        robot_urdf("wheel", mass, radius)
    message = str(info.value)
    assert "wheel mass and radius" in message and repr((mass, radius)) in message and "point-mass" in message


def test_unknown_variant_is_refused():
    """An unknown robot kind is refused, listing the known ones."""
    with pytest.raises(RobotDescriptionError, match=r"robot kind: got 'hexapod'.*'base', 'point-mass', 'wheel'"):
        robot_urdf("hexapod")


def test_missing_file_is_refused(tmp_path):
    """A URDF path that does not exist is refused, naming the path."""
    missing = tmp_path / "nope.urdf"
    with pytest.raises(RobotDescriptionError, match="URDF path.*nope.urdf.*an existing file"):
        load_description(missing)
