"""Figures of one gait: Fig. 6 (positions, velocities, torques), contact forces, power per motor.

Each ``plot_`` function draws into the axes it is given, or into a new
:class:`matplotlib.figure.Figure` (no pyplot, so no GUI backend: files are written by Agg; in a
notebook with the inline backend a pyplot figure, which the cell shows), and returns the figure. Units: time [s], angles [rad], rates [rad/s], torques [N m], forces [N], power [W].
Leg 1 is the left leg, in stance during the half step (transfer of support at its start).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .errors import PlotError
from .model import build_model
from .result import GaitResult
from .robot import WHEEL
from .transcription.energy import motor_constants, motor_power, motor_rates

BASE = ("x_h", "z_h")  # base translation: not a joint, left out of Fig. 6
DPI = 100
GAIT_SIZE = (11.0, 8.0)  # [in]
CONTACTS_SIZE = (9.0, 4.5)  # [in]
POWER_ROW = 1.8  # [in] per motor
POSITIVE_COLOR, REGENERATED_COLOR = "tab:red", "tab:green"


def joint_label(name: str) -> str:
    """``left_hip`` -> ``hip 1 (left)``; leg 1 is the stance leg of the half step."""
    for k, leg in enumerate(("left", "right"), start=1):
        if name.startswith(leg + "_"):
            return f"{name[len(leg) + 1:]} {k} ({leg})"
    return name


def _title(result: GaitResult) -> str:
    cfg = result.config
    robot = cfg.robot if cfg.robot == "base" else f"{cfg.robot} {cfg.extra_mass:g} kg"
    state = "" if result.success else f" [{result.status}]"
    return f"{robot}: v* {result.speed:.3f}, d_s/l {result.step_length_normalized:.3f}, c_et {result.cost_of_transport:.4f}{state}"


def new_figure(size: tuple[float, float]) -> Figure:
    """A plain Figure; in a notebook with the inline backend a pyplot one, so the cell shows it."""
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None and "inline" in pyplot.get_backend():
        return pyplot.figure(figsize=size, dpi=DPI, layout="constrained")
    return Figure(figsize=size, dpi=DPI, layout="constrained")


def _new_axes(rows: int, cols: int, size: tuple[float, float]) -> np.ndarray:
    return np.asarray(new_figure(size).subplots(rows, cols, sharex=True, squeeze=False))


def plot_gait(result: GaitResult, axes: np.ndarray | None = None) -> Figure:
    """Fig. 6: positions, velocities and torques over the half step (rows), the joints (first
    column: torso pitch, hips and knees) and, if there is one, the wheel (second column).

    axes: a (3, 2) array for a wheel robot, (3, 1) otherwise; None draws a new figure.
    """
    names = result.coordinate_names
    joints = [n for n in names if n not in BASE and n != WHEEL]
    has_wheel = WHEEL in names
    cols = 2 if has_wheel else 1
    if axes is None:
        axes = _new_axes(3, cols, GAIT_SIZE)
    else:
        axes = np.asarray(axes, dtype=object)
        if axes.size != 3 * cols:
            raise PlotError("axes", f"{axes.size} Axes", f"an array of 3 x {cols} Axes")
        axes = axes.reshape(3, cols)
    t = result.t
    rows = (("q", result.q, names, "position [rad]"), ("v", result.v, names, "velocity [rad/s]"),
            ("u", result.u, result.actuator_names, "torque [N m]"))
    for r, (what, data, columns, unit) in enumerate(rows):
        ax = axes[r, 0]
        for j, name in enumerate(joints):
            if name in columns:  # the same colour for a joint in every row
                ax.plot(t, data[:, columns.index(name)], color=f"C{j}", label=joint_label(name), gid=f"{what}:{name}")
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        if has_wheel:
            wax = axes[r, 1]
            if WHEEL in columns:
                wax.plot(t, data[:, columns.index(WHEEL)], color="k", label="wheel (relative to torso)", gid=f"{what}:{WHEEL}")
            wax.set_ylabel(unit)
            wax.grid(True, alpha=0.3)
    axes[0, 0].set_title("joints")
    axes[0, 0].legend(loc="best", fontsize="small", ncols=2)
    if has_wheel:
        axes[0, 1].set_title("reaction wheel")
        axes[0, 1].legend(loc="best", fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig = axes[0, 0].figure
    fig.suptitle(_title(result))
    return fig


def foot_forces(result: GaitResult) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(lam_x, lam_z) of each foot [N], keyed by foot frame, from the columns ``<foot>_x``/``_z``."""
    out = {}
    for foot in result.foot_frames:
        try:
            ix, iz = result.contact_names.index(f"{foot}_x"), result.contact_names.index(f"{foot}_z")
        except ValueError:
            raise PlotError("contact_names", list(result.contact_names), f"columns '{foot}_x' and '{foot}_z'") from None
        out[foot] = (result.lam[:, ix], result.lam[:, iz])
    return out


def plot_contact_forces(result: GaitResult, ax: Axes | None = None) -> Figure:
    """lam_x (dashed) and lam_z (solid) of each foot, the friction cone |lam_x| <= mu lam_z of
    eq. (6) shaded around lam_x, and the total normal force against its floor lambda_min (7)."""
    if ax is None:
        ax = _new_axes(1, 1, CONTACTS_SIZE)[0, 0]
    cfg, t = result.config, result.t
    forces = foot_forces(result)
    colors = ("tab:blue", "tab:orange")
    for k, (foot, (lam_x, lam_z)) in enumerate(forces.items()):
        leg = joint_label(foot).replace("foot ", "leg ")
        c = colors[k % 2]
        ax.plot(t, lam_z, color=c, label=f"lam_z {leg}", gid=f"lam_z:{foot}")
        ax.plot(t, lam_x, color=c, ls="--", label=f"lam_x {leg}", gid=f"lam_x:{foot}")
        cone = ax.fill_between(t, -cfg.mu * lam_z, cfg.mu * lam_z, color=c, alpha=0.12, lw=0, label=f"±mu lam_z {leg}")
        cone.set_gid(f"cone:{foot}")
    total = sum(lam_z for _, lam_z in forces.values())
    ax.plot(t, total, color="k", lw=1.0, label="total lam_z", gid="lam_z:total")
    ax.axhline(cfg.lambda_min, color="k", ls=":", lw=1.0, label=f"lambda_min = {cfg.lambda_min:g} N", gid="lambda_min")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"contact forces (mu = {cfg.mu:g})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small", ncols=2)
    return ax.figure


def motor_powers(result: GaitResult, rule: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Electrical power of each motor, eq. (12) with the sharp eta switch of (13), at waypoints
    i = 2..N with the rates of ``rule`` (default the configuration's rate rule, eq. (14)):
    (P (N - 1, nu) [W], mechanical u w (N - 1, nu) [W]).

    E_motor = h sum_i P_i, the result's ``energy_per_motor`` under its own rule.
    """
    cfg = result.config
    model = build_model(result.urdf)
    if tuple(model.actuator_names) != tuple(result.actuator_names):
        raise PlotError("actuator_names", list(result.actuator_names), f"the URDF's motors {list(model.actuator_names)}")
    order = [result.coordinate_names.index(n) for n in model.coordinate_names]
    w = motor_rates(result.v[:, order], model.B, rule or cfg.rate_rule)
    u = result.u[1:]
    m = motor_constants(cfg, model)
    return motor_power(u, w, m.resistive, m.eta_pos, m.eta_neg, None), u * w


def _steps(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Piecewise-constant curve: value i on [t_i, t_{i+1}] (len(t) = len(values) + 1)."""
    return np.repeat(t, 2)[1:-1], np.repeat(values, 2)


def plot_power(result: GaitResult, ax: Axes | Sequence[Axes] | None = None) -> Figure:
    """Power per motor, eq. (12): drawn energy (P > 0) and regenerated energy (P < 0) shaded apart.

    Each P_i holds over [t_{i-1}, t_i], so a shaded area is that motor's energy [J]; the
    mechanical power u w is the thin grey line. ax: None (one row per motor), one Axes (all motors
    overlaid) or a sequence of one Axes per motor.
    """
    P, mech = motor_powers(result)
    motors = result.actuator_names
    if ax is None:
        axes = list(_new_axes(len(motors), 1, (CONTACTS_SIZE[0], POWER_ROW * len(motors) + 1.0))[:, 0])
    elif isinstance(ax, Axes):
        axes = [ax] * len(motors)
    else:
        axes = list(ax)
        if len(axes) != len(motors):
            raise PlotError("ax", f"{len(axes)} Axes", f"one Axes, or one per motor ({len(motors)})")
    h = result.h
    for k, (motor, a) in enumerate(zip(motors, axes)):
        x, y = _steps(result.t, P[:, k])
        _, ym = _steps(result.t, mech[:, k])
        first = k == 0 or a is not axes[k - 1]
        a.plot(x, y, lw=1.2, label=f"P {joint_label(motor)}", gid=f"power:{motor}")
        a.plot(x, ym, lw=0.8, color="0.5", ls="--", label="u w (mechanical)" if first else None, gid=f"mechanical:{motor}")
        pos = a.fill_between(x, 0.0, np.maximum(y, 0.0), color=POSITIVE_COLOR, alpha=0.3, lw=0,
                             label="drawn (positive work)" if first else None)
        neg = a.fill_between(x, 0.0, np.minimum(y, 0.0), color=REGENERATED_COLOR, alpha=0.4, lw=0,
                             label="regenerated (negative work)" if first else None)
        pos.set_gid(f"positive:{motor}")
        neg.set_gid(f"regenerated:{motor}")
        e_pos, e_neg = h * np.maximum(P[:, k], 0).sum(), h * np.minimum(P[:, k], 0).sum()
        if len(set(map(id, axes))) > 1:
            a.text(0.01, 0.95, f"{joint_label(motor)}: {e_pos:.2f} J drawn, {abs(e_neg):.2f} J regenerated",
                   transform=a.transAxes, va="top", fontsize="small")
        a.set_ylabel("power [W]")
        a.grid(True, alpha=0.3)
        a.axhline(0.0, color="k", lw=0.5)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    fig = axes[0].figure
    rules = ", ".join(f"{e:.2f} J ({rule} rates)" for rule, e in result.energy_by_rule.items()) or f"{result.energy:.2f} J"
    fig.suptitle(f"motor power ({result.config.rate_rule} rates), E = {rules}")
    return fig


def write_figures(result: GaitResult, out: str | Path) -> dict[str, Path]:
    """gait.png, contacts.png and power.png of ``result`` in folder ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, fig in (("gait", plot_gait(result)), ("contacts", plot_contact_forces(result)), ("power", plot_power(result))):
        paths[name] = out / f"{name}.png"
        fig.savefig(paths[name], dpi=DPI)
    return paths
