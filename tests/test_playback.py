"""Playback: walks built from a half step, the meshcat scene and animation, the offline page, the live server."""

from __future__ import annotations

import base64
import dataclasses
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import umsgpack

from ernie_rws.cli import main
from ernie_rws.playback import (
    FPS,
    PlaybackError,
    RobotKinematics,
    draw_gaits,
    gait_html,
    play_gaits,
    recording_visualizer,
    robot_visuals,
    show_gaits,
    start_server,
    walk,
    write_html,
)
from ernie_rws.result import save_gait

from factories import synthetic_gait


@pytest.fixture(scope="module")
def synthetic_wheel():
    return synthetic_gait("wheel")


@pytest.fixture(scope="module")
def synthetic_point_mass():
    return synthetic_gait("point-mass")


def _commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a recorded page, decoded."""
    return [umsgpack.unpackb(base64.b64decode(c)) for c in re.findall(r'^\s*"([A-Za-z0-9+/=]{16,})",?$', page, re.MULTILINE)]


def _animation(vis) -> list[dict]:
    return umsgpack.unpackb(vis.window.tree.animation)["animations"]


def test_walk_repeats_the_half_step_with_legs_swapped(synthetic_wheel):
    """Step k is the half step with the legs swapped on odd k, x_h advanced by k d_s, the wheel turned on."""
    kin = RobotKinematics(synthetic_wheel)
    steps, N = 3, synthetic_wheel.N
    t, q = walk(synthetic_wheel, steps, kin)
    assert t.shape == (steps * (N - 1) + 1,) and q.shape == (len(t), len(synthetic_wheel.coordinate_names))
    np.testing.assert_allclose(t[-1], steps * synthetic_wheel.duration)
    assert np.all(np.diff(t) > 0)
    names = kin.robot.coordinate_names
    P = kin.robot.swap_legs()
    q0 = kin.to_model_q(synthetic_wheel.q)
    advance = np.zeros(len(names))
    advance[names.index("x_h")] = synthetic_wheel.step_length
    advance[names.index("wheel")] = q0[-1, names.index("wheel")] - q0[0, names.index("wheel")]
    np.testing.assert_allclose(q[N - 1 : 2 * N - 1], q0 @ P.T + advance, atol=1e-12)  # step 1: swapped
    np.testing.assert_allclose(q[2 * (N - 1) :], q0 + 2 * advance, atol=1e-12)  # step 2: as given
    assert np.all(np.diff(q[:, names.index("x_h")]) > 0), "the hip moves forward throughout"


def test_walk_keeps_the_stance_foot_on_the_ground(synthetic_wheel):
    """Over the walk every foot rests at z = 0 or above, and one foot touches the ground at every waypoint."""
    kin = RobotKinematics(synthetic_wheel)
    _, q = walk(synthetic_wheel, 4, kin)
    z = np.array([kin.robot.foot_positions(qi)[:, 1] for qi in q])
    assert z.min() > -1e-9
    assert np.all(z.min(axis=1) < 1e-9)


def test_visuals_come_from_the_urdf(synthetic_wheel, synthetic_point_mass):
    """Every URDF visual is drawn with its geometry and colour; only the wheel robot has the disc and its marker."""
    kin = RobotKinematics(synthetic_wheel)
    visuals = robot_visuals(kin.robot)
    urdf_count = sum(len(link.visuals) for link in kin.robot.description.urdf.robot.links)
    assert len(visuals) == urdf_count == 9
    by_name = {v.name: v for v in visuals}
    disc = by_name["wheel_disc"]
    assert type(disc.geometry).__name__ == "Cylinder" and disc.geometry.radiusTop == pytest.approx(0.10)
    # meshcat's cylinder axis (y) is turned onto the URDF's (z), which the URDF turns onto the axle (y)
    np.testing.assert_allclose(np.abs(disc.origin[:3, 1]), [0, 1, 0], atol=1e-12)
    assert by_name["wheel_marker"].material.color == 0xF2F2F2
    torso = next(v for v in visuals if v.link == "torso")
    assert torso.material.color == 0xF2CC1A  # torso_yellow, resolved from the named material
    assert not any(v.link == "wheel" for v in robot_visuals(RobotKinematics(synthetic_point_mass).robot))


def test_link_placements_match_pinocchio_feet(synthetic_wheel):
    """The foot links are drawn where ErnieModel.foot_positions puts the feet."""
    kin = RobotKinematics(synthetic_wheel)
    for q in kin.to_model_q(synthetic_wheel.q)[::5]:
        M = kin.placements(q)
        feet = np.array([M[f][[0, 2], 3] for f in kin.robot.foot_frames])
        np.testing.assert_allclose(feet, kin.robot.foot_positions(q), atol=1e-12)


def test_animation_is_real_time_and_turns_the_wheel(synthetic_wheel):
    """At speed factor F the clip lasts K T / F; the wheel link turns by pitch + wheel angle, frame by frame."""
    steps, F = 2, 0.5
    vis = recording_visualizer()
    info = draw_gaits(vis, synthetic_wheel, steps=steps, speed_factor=F)
    assert info.duration == pytest.approx(steps * synthetic_wheel.duration / F)
    clips = {a["path"]: a["clip"] for a in _animation(vis)}
    wheel = clips["/meshcat/gaits/0/robot/wheel"]
    assert wheel["fps"] == FPS
    quat = next(tr for tr in wheel["tracks"] if tr["name"] == ".quaternion")["keys"]
    times = np.array([k["time"] for k in quat]) / wheel["fps"]
    assert times[-1] == pytest.approx(info.duration, abs=1 / FPS)
    # rotation about +y: quaternion (x, y, z, w) = (0, sin(a/2), 0, cos(a/2))
    xyzw = np.array([k["value"] for k in quat])
    np.testing.assert_allclose(xyzw[:, [0, 2]], 0.0, atol=1e-9)
    angle = np.unwrap(2 * np.arctan2(xyzw[:, 1], xyzw[:, 3]))
    t, q = walk(synthetic_wheel, steps)
    names = RobotKinematics(synthetic_wheel).robot.coordinate_names
    expected = np.interp(times * F, t, q[:, names.index("pitch")] + q[:, names.index("wheel")])
    np.testing.assert_allclose(angle - angle[0], expected - expected[0], atol=1e-6)
    assert angle[-1] - angle[0] > 2 * np.pi, "the wheel turns more than once in the walk"


def test_gaits_side_by_side_are_offset_and_labelled(synthetic_wheel, synthetic_point_mass):
    """Two gaits walk in lanes 0.6 m apart, each with its label; only the wheel robot has a wheel."""
    page, info = gait_html([synthetic_wheel, synthetic_point_mass], steps=2, labels=["RWS", "point mass"])
    assert info.lanes == (0.0, -0.6) and info.labels == ("RWS", "point mass")
    commands = _commands(page)
    lanes = {c["path"]: c["matrix"] for c in commands if c["type"] == "set_transform" and re.fullmatch(r"/meshcat/gaits/\d", c["path"])}
    assert lanes["/meshcat/gaits/1"][13] == pytest.approx(-0.6)  # column-major 4x4: y translation
    texts = {c["path"]: c["object"]["textures"][0]["text"] for c in commands
             if c["type"] == "set_object" and c["path"].endswith("/label")}
    assert texts == {"/meshcat/gaits/0/label": "RWS", "/meshcat/gaits/1/label": "point mass"}
    drawn = {c["path"] for c in commands if c["type"] == "set_object"}
    assert "/meshcat/gaits/0/robot/wheel/wheel_disc" in drawn
    assert not any(p.startswith("/meshcat/gaits/1/robot/wheel") for p in drawn)
    assert "/meshcat/ground" in drawn
    assert commands[-1]["type"] == "set_animation", "the animation comes after every object it moves"


def test_default_labels_name_the_transcription(synthetic_wheel):
    """Without labels, each lane reads robot, mass, the gait's transcription and c_et: a hybrid gait beside the
    contact-implicit one of the same robot is told apart."""
    hybrid = dataclasses.replace(synthetic_wheel, config=synthetic_wheel.config.replace(transcription="hybrid"))
    _, info = gait_html([synthetic_wheel, hybrid], steps=2)
    cet = f"{synthetic_wheel.cost_of_transport:.3f}"
    assert info.labels == (f"wheel 10 kg, contact-implicit, c_et {cet}", f"wheel 10 kg, hybrid, c_et {cet}")


def test_html_is_self_contained(tmp_path, synthetic_wheel):
    """The page carries meshcat's viewer (three.js) inline and loads nothing from the network."""
    path = write_html(synthetic_wheel, tmp_path / "gait.html", steps=2)
    page = path.read_text()
    assert "<script src" not in page and "import(" not in page
    assert "MeshCat.Viewer" in page and "WebGLRenderer" in page
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", page))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls
    assert "window.ernieSeek" in page


def test_bad_arguments_are_refused(synthetic_wheel):
    """steps, speed_factor and labels are checked, naming the field."""
    vis = recording_visualizer()
    with pytest.raises(PlaybackError, match="steps"):
        draw_gaits(vis, synthetic_wheel, steps=0)
    with pytest.raises(PlaybackError, match="speed_factor"):
        draw_gaits(vis, synthetic_wheel, speed_factor=0.0)
    with pytest.raises(PlaybackError, match="labels"):
        draw_gaits(vis, [synthetic_wheel], labels=["a", "b"])
    with pytest.raises(PlaybackError, match="results"):
        draw_gaits(vis, [])


def test_notebook_display_embeds_the_page(synthetic_wheel):
    """show_gaits returns an IPython HTML iframe holding the whole page."""
    html = show_gaits(synthetic_wheel, steps=1).data
    assert html.count("<iframe srcdoc=") == 1 and "MeshCat.Viewer" in html and "window.ernieSeek" in html


def _listening(port: int) -> set[str]:
    """Local addresses listening on a TCP port, from /proc/net/tcp{,6}."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except FileNotFoundError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:  # 0A: LISTEN
                found.add(".".join(str(int(addr[i : i + 2], 16)) for i in (6, 4, 2, 0)) if len(addr) == 8 else addr)
    return found


def test_live_server_binds_loopback_only(synthetic_wheel):
    """The meshcat server's web and ZeroMQ sockets listen on 127.0.0.1 only, and it serves the viewer and scene."""
    server = start_server()
    try:
        web_port = int(re.search(r":(\d+)/", server.web_url).group(1))
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert server.web_url.startswith("http://127.0.0.1:")
        assert _listening(web_port) == {"127.0.0.1"}
        assert _listening(zmq_port) == {"127.0.0.1"}
        with urllib.request.urlopen(server.web_url, timeout=10) as r:
            assert r.status == 200 and b"MeshCat" in r.read()
        vis, url = play_gaits(synthetic_wheel, steps=1, server=server)
        assert url == server.web_url
        scene = vis.static_html()  # the server's own record of what it was sent
        assert scene.count("handle_command_bytearray") > 20
        vis.close()
    finally:
        server.close()
    assert server.process.poll() is not None


def test_cli_play_html_writes_a_page(tmp_path, capsys, synthetic_wheel, synthetic_point_mass):
    """`ernie-rws play A.npz B.npz --html OUT` writes one page with both gaits and says where."""
    a, b = save_gait(synthetic_wheel, tmp_path / "a.npz"), save_gait(synthetic_point_mass, tmp_path / "b.npz")
    out = tmp_path / "out" / "play.html"
    assert main(["play", str(a), str(b), "--steps", "2", "--speed-factor", "0.5", "--html", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    page = out.read_text()
    assert "/meshcat/gaits/1/robot" in str([c["path"] for c in _commands(page)])


def test_cli_play_serves_until_interrupted(tmp_path, synthetic_wheel):
    """Without --html, `ernie-rws play` prints a loopback URL, serves the viewer, and stops cleanly on Ctrl-C."""
    gait = save_gait(synthetic_wheel, tmp_path / "a.npz")
    cli = "import sys; from ernie_rws.cli import main; sys.exit(main())"
    proc = subprocess.Popen([sys.executable, "-c", cli, "play", str(gait), "--steps", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+/static/", line)
        assert url, line + proc.stderr.read() if proc.poll() is not None else line
        assert "Ctrl-C" in proc.stdout.readline()
        with urllib.request.urlopen(url.group(0), timeout=10) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
        assert proc.returncode == 0 and "stopped" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_solved_walk_joins_steps_without_a_jump(wheel_gait):
    """For the optimised wheel gait (conftest), step k + 1 begins where step k ends: the dropped first waypoint
    of each step (legs swapped, x_h and wheel advanced) equals the kept last one; a foot is always on the ground."""
    kin = RobotKinematics(wheel_gait)
    steps, N = 3, wheel_gait.N
    _, q = walk(wheel_gait, steps, kin)
    P = kin.robot.swap_legs()
    q0 = kin.to_model_q(wheel_gait.q)
    names = kin.robot.coordinate_names
    advance = np.zeros(len(names))
    for name in ("x_h", "wheel"):
        advance[names.index(name)] = q0[-1, names.index(name)] - q0[0, names.index(name)]
    for k in range(1, steps):
        first = (q0[0] @ P.T if k % 2 else q0[0]) + k * advance  # what walk() drops
        np.testing.assert_allclose(q[k * (N - 1)], first, atol=1e-6)
    z = np.array([kin.robot.foot_positions(qi)[:, 1] for qi in q])
    assert z.min() > -1e-6 and np.all(z.min(axis=1) < 1e-6), "a foot is on the ground throughout the walk"
