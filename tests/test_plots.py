"""Gait figures: the plotted data are the result's arrays, the shaded areas its energies, the files PNGs."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from matplotlib.figure import Figure

from ernie_rws.cli import main
from ernie_rws.plots import (
    CONTACTS_SIZE,
    DPI,
    GAIT_SIZE,
    PlotError,
    motor_powers,
    plot_contact_forces,
    plot_gait,
    plot_power,
)
from ernie_rws.result import save_gait

from factories import synthetic_gait


@pytest.fixture(scope="module", params=["wheel", "point-mass"])
def gait(request):
    return synthetic_gait(request.param)


def _by_gid(fig: Figure) -> dict:
    out = {}
    for ax in fig.axes:
        for artist in [*ax.lines, *ax.collections]:
            if artist.get_gid():
                out[artist.get_gid()] = artist
    return out


def _area(collection) -> float:
    """Signed area of a fill_between polygon (shoelace; positive above the axis, negative below)."""
    total = 0.0
    for path in collection.get_paths():
        x, y = path.vertices[:, 0], path.vertices[:, 1]
        total += abs(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) * (1 if y.sum() >= 0 else -1)
    return total


def test_gait_figure_plots_the_result_arrays(gait):
    """Fig. 6: every joint's q, v and u line is the result's column; the wheel has its own column of axes."""
    fig = plot_gait(gait)
    lines = _by_gid(fig)
    has_wheel = "wheel" in gait.coordinate_names
    assert len(fig.axes) == (6 if has_wheel else 3)
    for name in ("pitch", "left_hip", "left_knee", "right_hip", "right_knee") + (("wheel",) if has_wheel else ()):
        i = gait.coordinate_names.index(name)
        np.testing.assert_array_equal(lines[f"q:{name}"].get_xdata(), gait.t)
        np.testing.assert_array_equal(lines[f"q:{name}"].get_ydata(), gait.q[:, i])
        np.testing.assert_array_equal(lines[f"v:{name}"].get_ydata(), gait.v[:, i])
    for k, name in enumerate(gait.actuator_names):
        np.testing.assert_array_equal(lines[f"u:{name}"].get_ydata(), gait.u[:, k])
    assert "u:pitch" not in lines, "the torso pitch has no motor"
    assert not any(g.startswith(("q:x_h", "q:z_h")) for g in lines)


def test_gait_figure_draws_into_given_axes(gait):
    """Given axes are used (and their figure returned); a wrong number of axes is refused."""
    cols = 2 if "wheel" in gait.coordinate_names else 1
    fig = Figure()
    axes = fig.subplots(3, cols, squeeze=False)
    assert plot_gait(gait, axes) is fig
    with pytest.raises(PlotError, match="axes"):
        plot_gait(gait, Figure().subplots(2, 2))


def test_contact_forces_show_the_cone_and_the_floor(gait):
    """lam lines are the result's columns, the cone spans +-mu lam_z, the floor is lambda_min."""
    fig = plot_contact_forces(gait)
    art = _by_gid(fig)
    mu, lam_min = gait.config.mu, gait.config.lambda_min
    total = 0
    for foot in gait.foot_frames:
        lam_x = gait.lam[:, gait.contact_names.index(f"{foot}_x")]
        lam_z = gait.lam[:, gait.contact_names.index(f"{foot}_z")]
        np.testing.assert_array_equal(art[f"lam_x:{foot}"].get_ydata(), lam_x)
        np.testing.assert_array_equal(art[f"lam_z:{foot}"].get_ydata(), lam_z)
        vertices = art[f"cone:{foot}"].get_paths()[0].vertices
        assert vertices[:, 1].max() == pytest.approx(mu * lam_z.max())
        assert vertices[:, 1].min() == pytest.approx(-mu * lam_z.max())
        total = total + lam_z
    np.testing.assert_allclose(art["lam_z:total"].get_ydata(), total)
    np.testing.assert_array_equal(art["lambda_min"].get_ydata(), [lam_min, lam_min])
    assert lam_min == 10.0


def test_motor_powers_integrate_to_the_energy(gait):
    """h sum_i P_i of eq. (12) per motor is the result's energy_per_motor."""
    P, mech = motor_powers(gait)
    assert P.shape == mech.shape == (gait.N - 1, len(gait.actuator_names))
    np.testing.assert_allclose(gait.h * P.sum(axis=0), gait.energy_per_motor, rtol=1e-12, atol=1e-12)


def test_power_shading_is_drawn_and_regenerated_energy(gait):
    """Per motor, the positive shaded area is the energy drawn and the negative one the energy regenerated [J]."""
    fig = plot_power(gait)
    assert len(fig.axes) == len(gait.actuator_names)
    art = _by_gid(fig)
    P, _ = motor_powers(gait)
    h = gait.h
    for k, motor in enumerate(gait.actuator_names):
        drawn, regenerated = _area(art[f"positive:{motor}"]), _area(art[f"regenerated:{motor}"])
        assert drawn == pytest.approx(h * np.maximum(P[:, k], 0).sum(), rel=1e-9, abs=1e-12)
        assert regenerated == pytest.approx(h * np.minimum(P[:, k], 0).sum(), rel=1e-9, abs=1e-12)
        assert drawn + regenerated == pytest.approx(gait.energy_per_motor[k], rel=1e-9, abs=1e-12)
        if motor != "wheel":
            assert regenerated == 0.0, "limb motors do not regenerate (eta_neg = 0)"
    if "wheel" in gait.actuator_names:
        assert _area(art["regenerated:wheel"]) < -1.0, "the fully regenerative wheel gives energy back"


def test_power_overlays_on_one_axes(gait):
    """Given one Axes, every motor's power is drawn on it."""
    ax = Figure().subplots()
    plot_power(gait, ax)
    assert {f"power:{m}" for m in gait.actuator_names} <= set(_by_gid(ax.figure))


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def test_cli_plot_writes_three_pngs(tmp_path, capsys):
    """`ernie-rws plot GAIT --out DIR` writes gait.png, contacts.png, power.png of the figure sizes and prints them."""
    g = synthetic_gait("wheel")
    path = save_gait(g, tmp_path / "g.npz")
    assert main(["plot", str(path), "--out", str(tmp_path / "figs")]) == 0
    printed = capsys.readouterr().out
    sizes = {"gait": GAIT_SIZE, "contacts": CONTACTS_SIZE}
    for name in ("gait", "contacts", "power"):
        png = tmp_path / "figs" / f"{name}.png"
        assert str(png) in printed
        assert png.stat().st_size > 10_000
        w, h = _png_size(png)
        if name in sizes:
            assert (w, h) == (round(sizes[name][0] * DPI), round(sizes[name][1] * DPI))
        else:
            assert w == round(CONTACTS_SIZE[0] * DPI) and h > w  # one row per motor


def test_power_of_the_solved_gait_is_its_reported_energy(wheel_gait):
    """For the optimised wheel gait (conftest), the plotted power integrates to the optimiser's energy per motor."""
    P, _ = motor_powers(wheel_gait)
    np.testing.assert_allclose(wheel_gait.h * P.sum(axis=0), wheel_gait.energy_per_motor, rtol=1e-9, atol=1e-12)
    fig = plot_power(wheel_gait)
    art = _by_gid(fig)
    total = sum(_area(art[f"positive:{m}"]) + _area(art[f"regenerated:{m}"]) for m in wheel_gait.actuator_names)
    assert total == pytest.approx(wheel_gait.energy, rel=1e-9)
