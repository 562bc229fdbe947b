"""The result of one gait optimisation, and its gait file (``.npz``, loaded without pickle).

Trajectories have time along axis 0: ``t`` (N,), ``q`` and ``v`` (N, nv), ``u`` (N, nu), ``lam``
(N, n_lam). Contact variables, in ``lam`` order: (x, z) force of each foot [N], then the knee
hardstop torque of each knee [N m].
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import ProblemConfig
from .errors import GaitFileError
from .files import atomic_write
from .model import LEG_LENGTH, cost_of_transport, froude_speed
from .transcription import transcription_class

FORMAT = "ernie-rws-gait"
FORMAT_VERSION = 1
ARRAYS = ("t", "q", "v", "u", "lam")


@dataclass(eq=False)
class GaitResult:
    """An optimised (or, with ``success=False``, the last unconverged) half-step gait.

    Units: t [s], q [m, rad], v [m/s, rad/s], u [N m], lam [N, N m], h [s], energy [J],
    solve_time [s]; cost_of_transport c_et = E / (m g d_s) [-] with the sharp eta switch of eq. (13)
    and the configuration's rate rule (with ``energy="split"`` this is the NLP's own objective);
    ``cost_of_transport_smooth`` the value with the C1 eta blend of width ``config.eta_band``.
    ``energy_by_rule``: E [J] under each rate rule of eq. (14) ("trapezoid", "backward-euler").
    ``duals``: IPOPT's multipliers (bounds, constraints) at the last iterate, for warm starts.

    A gait of the hybrid transcription (``config.transcription`` "hybrid") holds its 2 N + 1
    collocation points (knots and midpoints, spacing h / 2: ``h`` is that spacing), the last one just
    before the touchdown; ``impact`` holds the rest of its solution: ``v_plus`` (nv) the velocity after
    the impact [m/s, rad/s], ``impulse`` (2) the touchdown impulse (x, z) [N s], ``a`` (2 N + 1, nv) the
    accelerations at the points [m/s^2, rad/s^2]. Its energy is Simpson's rule along the collocation
    polynomials; ``energy_by_rule`` is then empty (there is no rate rule).
    """

    config: ProblemConfig
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    coordinate_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    contact_names: tuple[str, ...]
    foot_frames: tuple[str, ...]
    urdf: str
    total_mass: float
    success: bool
    status: str
    iterations: int
    solve_time: float
    complementarity_residual: float
    violations: dict[str, float]
    energy: float
    energy_per_motor: np.ndarray
    cost_of_transport: float
    cost_of_transport_smooth: float
    stages: list[dict] = field(default_factory=list)
    seed: str = ""
    energy_by_rule: dict[str, float] = field(default_factory=dict)
    duals: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    impact: dict | None = field(default=None, repr=False)

    # -- derived figures -------------------------------------------------------------------
    @property
    def N(self) -> int:
        return len(self.t)

    @property
    def h(self) -> float:
        """Time step [s]."""
        return float(self.t[1] - self.t[0])

    @property
    def duration(self) -> float:
        """T = (N - 1) h [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def step_length(self) -> float:
        """d_s = x_h(N) - x_h(1) [m]."""
        i = self.coordinate_names.index("x_h")
        return float(self.q[-1, i] - self.q[0, i])

    @property
    def speed(self) -> float:
        """Normalized speed v* = d_s / (T sqrt(g l)) [-]."""
        return froude_speed(self.step_length, self.duration)

    @property
    def step_length_normalized(self) -> float:
        """d_s / l [-]."""
        return self.step_length / LEG_LENGTH

    @property
    def max_constraint_violation(self) -> float:
        return max(self.violations.values()) if self.violations else float("nan")

    def is_optimal(self) -> bool:
        """IPOPT converged and the complementarity residual is within the configured tolerance."""
        return bool(self.success) and self.complementarity_residual <= self.config.complementarity_tol * (1 + 1e-6)

    def cost_of_transport_by_rule(self) -> dict[str, float]:
        """c_et = E / (m g d_s) [-] under each rate rule of ``energy_by_rule``."""
        return {rule: (cost_of_transport(e, self.total_mass, self.step_length) if self.step_length > 0 else math.nan)
                for rule, e in self.energy_by_rule.items()}

    def summary(self) -> dict:
        """Scalar figures as plain Python values, JSON-ready."""
        by_rule = {}
        for rule, e in self.energy_by_rule.items():
            key = rule.replace("-", "_")
            by_rule[f"energy_{key}"] = float(e)
            by_rule[f"cost_of_transport_{key}"] = float(self.cost_of_transport_by_rule()[rule])
        return {
            "success": bool(self.success),
            "status": self.status,
            "robot": self.config.robot,
            "added_mass": float(self.config.extra_mass),
            "energy_model": self.config.energy,
            "rate_rule": self.config.rate_rule,
            "transcription": self.config.transcription,
            "cost_of_transport": float(self.cost_of_transport),
            "cost_of_transport_smooth": float(self.cost_of_transport_smooth),
            "energy": float(self.energy),
            **by_rule,
            "energy_per_motor": dict(zip(self.actuator_names, map(float, self.energy_per_motor))),
            "speed": float(self.speed),
            "step_length": float(self.step_length_normalized),
            "step_length_m": float(self.step_length),
            "h": float(self.h),
            "total_mass": float(self.total_mass),
            "iterations": int(self.iterations),
            "solve_time_s": float(self.solve_time),
            "complementarity_residual": float(self.complementarity_residual),
            "max_constraint_violation": float(self.max_constraint_violation),
            "seed": self.seed,
        }

    def __str__(self) -> str:
        """The summary lines the CLI prints."""
        s = self.summary()
        verdict = "OPTIMAL" if self.is_optimal() else "NOT CONVERGED (not an optimum)"
        rules = self.cost_of_transport_by_rule()
        other = "".join(f", {rule} {c:.5f}" for rule, c in rules.items() if rule != self.config.rate_rule)
        energy_model = transcription_class(self.config).describe(self.config)
        if rules:  # a transcription with rate rules books the energy under both, and under the smoothed eta
            energy_model += f"{other}; smoothed eta {s['cost_of_transport_smooth']:.5f}"
        lines = [
            f"{verdict}: {s['status']} after {s['iterations']} IPOPT iterations in {s['solve_time_s']:.1f} s",
            f"  robot {s['robot']} (+{s['added_mass']:g} kg), total mass {s['total_mass']:.1f} kg, seed {s['seed'] or 'built-in'}",
            f"  cost of transport c_et  {s['cost_of_transport']:.5f}   ({energy_model})",
            f"  normalized speed        {s['speed']:.4f}",
            f"  normalized step length  {s['step_length']:.4f}   ({s['step_length_m']:.3f} m, h = {1000 * s['h']:.2f} ms)",
            f"  energy per half step    {s['energy']:.3f} J   ("
            + ", ".join(f"{k} {v:.2f}" for k, v in s["energy_per_motor"].items()) + ")",
            f"  complementarity residual {s['complementarity_residual']:.2e}, "
            f"largest constraint violation {s['max_constraint_violation']:.2e}",
        ]
        return "\n".join(lines)

    def metadata(self) -> dict:
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "coordinate_names": list(self.coordinate_names),
            "velocity_names": list(self.coordinate_names),
            "actuator_names": list(self.actuator_names),
            "contact_names": list(self.contact_names),
            "foot_frames": list(self.foot_frames),
            "config": self.config.to_dict(),
            "solver": {
                "success": bool(self.success),
                "status": self.status,
                "iterations": int(self.iterations),
                "solve_time_s": float(self.solve_time),
                "complementarity_residual": float(self.complementarity_residual),
                "violations": {k: float(v) for k, v in self.violations.items()},
                "stages": self.stages,
                "seed": self.seed,
            },
            "figures": self.summary(),
            "total_mass": self.total_mass,
            "energy_per_motor": [float(e) for e in self.energy_per_motor],
            "energy_by_rule": {k: float(v) for k, v in self.energy_by_rule.items()},
            **({"impact": {k: np.asarray(v, dtype=float).tolist() for k, v in self.impact.items()}} if self.impact else {}),
            "urdf": self.urdf,
        }


def cached_gait(path: str | Path, make) -> GaitResult:
    """The gait file at ``path`` if it exists, else ``make()``'s result, saved there first (resumable scripts)."""
    path = Path(path)
    if path.exists():
        return load_gait(path)
    result = make()
    save_gait(result, path)
    return result


def save_gait(result: GaitResult, path: str | Path) -> Path:
    """Write a gait file atomically (:func:`~ernie_rws.files.atomic_write`: temporary file, fsync, rename)."""
    meta = json.dumps(result.metadata(), default=json_default)
    duals = {} if result.duals is None else {"dual_x": result.duals[0], "dual_g": result.duals[1]}
    return atomic_write(path, lambda fh: np.savez(fh, t=result.t, q=result.q, v=result.v, u=result.u, lam=result.lam,
                                                  metadata=np.array(meta), **duals), binary=True)


def json_default(x):
    """JSON encoder fallback for numpy scalars and arrays."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serializable: {type(x)}")


def _unreadable(exc: Exception) -> str:
    """Why a file is not a gait file, in words that do not invite unpickling it."""
    text = str(exc)
    if "pickle" in text:
        why = "it holds Python objects, which a gait file never does (refused, not loaded)"
    elif isinstance(exc, (zipfile.BadZipFile, EOFError)) or "zip" in text.lower():
        why = f"it is not a complete zip archive ({type(exc).__name__})"
    elif isinstance(exc, json.JSONDecodeError):
        why = f"its metadata is not valid JSON ({exc.msg})"
    else:
        why = f"{type(exc).__name__}: {text}"
    return f"not a gait file (.npz, written by save_gait): {why}"


def load_gait(path: str | Path) -> GaitResult:
    """Read a gait file; validates the arrays' shapes against the names in its metadata."""
    path = Path(path)
    if not path.is_file():
        raise GaitFileError(path, "no such file")
    with open(path, "rb") as fh:
        if fh.read(4) != b"PK\x03\x04":
            raise GaitFileError(path, "not a gait file (.npz, written by save_gait): it is not a zip archive, "
                                      "as every numpy .npz file is")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k], dtype=float) for k in ARRAYS if k in data.files}
            missing = [k for k in ARRAYS + ("metadata",) if k not in data.files]
            if missing:
                raise GaitFileError(path, f"missing arrays {missing}; a gait file holds {list(ARRAYS) + ['metadata']}")
            meta = json.loads(str(data["metadata"]))
            duals = (np.asarray(data["dual_x"], dtype=float), np.asarray(data["dual_g"], dtype=float)) \
                if "dual_x" in data.files and "dual_g" in data.files else None
    except GaitFileError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:  # zipfile, pickle refusal, JSON
        raise GaitFileError(path, _unreadable(exc)) from None
    if meta.get("format") != FORMAT:
        raise GaitFileError(path, f"metadata format {meta.get('format')!r}; expected {FORMAT!r}")
    try:
        names = {k: tuple(meta[k]) for k in ("coordinate_names", "actuator_names", "contact_names", "foot_frames")}
        N = arrays["t"].shape[0]
        expected = {"t": (N,), "q": (N, len(names["coordinate_names"])), "v": (N, len(names["coordinate_names"])),
                    "u": (N, len(names["actuator_names"])), "lam": (N, len(names["contact_names"]))}
        for k, shape in expected.items():
            if arrays[k].shape != shape:
                raise GaitFileError(path, f"array {k!r} has shape {arrays[k].shape}; its metadata names imply {shape}")
            if not np.all(np.isfinite(arrays[k])):
                raise GaitFileError(path, f"array {k!r} holds NaN or inf")
        config = ProblemConfig.from_dict(meta["config"])
        points = transcription_class(config).point_count(config)
        if points != N:
            raise GaitFileError(path, f"{N} points in the arrays but N={config.N} in the configuration "
                                      f"({config.transcription}: {points} points)")
        solver, figures = meta["solver"], meta["figures"]
        return GaitResult(
            config=config, **arrays, **names, urdf=meta["urdf"], total_mass=float(meta["total_mass"]),
            success=bool(solver["success"]), status=str(solver["status"]), iterations=int(solver["iterations"]),
            solve_time=float(solver["solve_time_s"]), complementarity_residual=float(solver["complementarity_residual"]),
            violations=dict(solver["violations"]), energy=float(figures["energy"]),
            energy_per_motor=np.asarray(meta["energy_per_motor"], dtype=float),
            cost_of_transport=float(figures["cost_of_transport"]),
            cost_of_transport_smooth=float(figures["cost_of_transport_smooth"]),
            stages=list(solver.get("stages", [])), seed=str(solver.get("seed", "")),
            energy_by_rule={str(k): float(v) for k, v in meta.get("energy_by_rule", {}).items()}, duals=duals,
            impact={k: np.asarray(v, dtype=float) for k, v in meta["impact"].items()} if "impact" in meta else None,
        )
    except GaitFileError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise GaitFileError(path, f"metadata incomplete or invalid ({type(exc).__name__}: {exc})") from None
