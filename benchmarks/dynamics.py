"""Benchmark: the CasADi dynamics on 60 states (one waypoint set, N = 60) against a loop over Pinocchio's C++.

For the base biped and the 10 kg reaction-wheel biped it times

- M and the bias C v + G at 60 states: one call of ``Function.map(60)`` on stacked (q, v), 60 Python calls of
  the unmapped CasADi function, and a Python loop of 60 ``pinocchio.crba`` + ``nonLinearEffects``;
- their first derivatives (M, d b / d q, d b / d v): a CasADi Jacobian function mapped over 60 states against
  60 ``pinocchio.computeRNEADerivatives`` (which returns M as d tau / d a);
- the time to build the functions.

Times are per batch of 60 states (the best of several repetitions, each of many calls). Pinocchio's inputs
are converted to its q beforehand, so its loop times only the algorithms and the Python calls. The derivative
reference runs on the planar base written as three single-DOF joints: Pinocchio 4.1's RNEA derivatives are
wrong for the composite base joint (tests/test_dynamics.py), its timing is the same. Every row also reports
the largest difference between the two results, so the timed numbers are the same numbers.

Run: ``python benchmarks/dynamics.py [--states 60] [--seconds 0.05]``. On a shared machine the best of many short
repetitions is the least disturbed estimate; the load average is printed with the table.
"""

from __future__ import annotations

import argparse
import os
import time
import timeit

import casadi as ca
import numpy as np
import pinocchio as pin

from ernie_rws.dynamics import build_dynamics
from ernie_rws.model import build_model


def chain_model(model: pin.Model) -> pin.Model:
    """``model`` with its composite planar base (PX, PZ, RY) as three single-DOF joints: same q, v and dynamics."""
    chain = pin.Model()
    chain.gravity = model.gravity
    parent = 0
    for part, name in zip(model.joints[1].extract().joints, ("x", "z", "pitch")):
        parent = chain.addJoint(parent, part, pin.SE3.Identity(), f"base_{name}")
    ids = {1: parent}
    chain.appendBodyToJoint(parent, model.inertias[1], pin.SE3.Identity())
    for j in range(2, model.njoints):
        ids[j] = chain.addJoint(ids[model.parents[j]], model.joints[j], model.jointPlacements[j], model.names[j])
        chain.appendBodyToJoint(ids[j], model.inertias[j], pin.SE3.Identity())
    return chain


def per_call(fn, seconds: float, repeat: int = 25) -> float:
    """Best time of one call of ``fn`` [s] over ``repeat`` repetitions of about ``seconds`` each (the least disturbed)."""
    timer = timeit.Timer(fn)
    number, elapsed = timer.autorange()
    number = max(1, int(number * seconds / max(elapsed, 1e-9)))
    return min(timer.repeat(repeat=repeat, number=number)) / number


def timed_build(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def random_states(robot, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(nv, n) arrays of q and v: hip near standing height, angles over a full turn."""
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-np.pi, np.pi, (robot.nv, n))
    Q[0], Q[1] = rng.uniform(-1.0, 1.0, n), rng.uniform(0.4, 0.8, n)
    return Q, rng.normal(0.0, 3.0, (robot.nv, n))


def bench(kind: str, n: int, seconds: float) -> tuple[list[tuple], list[tuple]]:
    robot, t_model = timed_build(lambda: build_model(kind=kind, mass=10.0))
    dyn, t_dyn = timed_build(lambda: build_dynamics(robot))
    nv = robot.nv
    q, v = ca.SX.sym("q", nv), ca.SX.sym("v", nv)

    def make_mb():
        return ca.Function("M_and_bias", [q, v], [dyn.mass_matrix(q), dyn.bias(q, v)], ["q", "v"], ["M", "b"])

    def make_jac():
        b = dyn.bias(q, v)
        return ca.Function("M_and_bias_derivatives", [q, v], [dyn.mass_matrix(q), ca.jacobian(b, q), ca.jacobian(b, v)],
                           ["q", "v"], ["M", "db_dq", "db_dv"])

    mb, t_mb = timed_build(make_mb)
    mb_map, t_mb_map = timed_build(lambda: mb.map(n))
    jac, t_jac = timed_build(make_jac)
    jac_map, t_jac_map = timed_build(lambda: jac.map(n))

    Q, V = random_states(robot, n)
    Qd, Vd = ca.DM(Q), ca.DM(V)
    columns = [(ca.DM(Q[:, k]), ca.DM(V[:, k])) for k in range(n)]
    qs = [robot.to_pinocchio_q(Q[:, k]) for k in range(n)]
    vs = [V[:, k].copy() for k in range(n)]
    zero = np.zeros(nv)
    model, data = robot.model, robot.model.createData()
    chain = chain_model(model)
    cdata = chain.createData()

    def pin_mb():
        for qp, vp in zip(qs, vs):
            pin.crba(model, data, qp)
            pin.nonLinearEffects(model, data, qp, vp)

    def pin_jac():
        for qp, vp in zip(qs, vs):
            pin.computeRNEADerivatives(chain, cdata, qp, vp, zero)

    def ca_loop_mb():
        for qk, vk in columns:
            mb(qk, vk)

    def ca_loop_jac():
        for qk, vk in columns:
            jac(qk, vk)

    # the same numbers: largest difference between CasADi and Pinocchio over the batch
    M_all, b_all = (np.asarray(x) for x in mb_map(Qd, Vd))
    JM_all, dq_all, dv_all = (np.asarray(x) for x in jac_map(Qd, Vd))
    diff_mb = diff_jac = 0.0
    for k, (qp, vp) in enumerate(zip(qs, vs)):
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        blk = slice(k * nv, (k + 1) * nv)
        diff_mb = max(diff_mb, np.abs(M_all[:, blk] - M).max(), np.abs(b_all[:, k] - pin.nonLinearEffects(model, data, qp, vp)).max())
        pin.computeRNEADerivatives(chain, cdata, qp, vp, zero)
        Mc = np.triu(cdata.M) + np.triu(cdata.M, 1).T
        diff_jac = max(diff_jac, np.abs(JM_all[:, blk] - Mc).max(), np.abs(dq_all[:, blk] - cdata.dtau_dq).max(),
                       np.abs(dv_all[:, blk] - cdata.dtau_dv).max())

    rows = [
        (kind, "M, b", per_call(lambda: mb_map(Qd, Vd), seconds), per_call(ca_loop_mb, seconds), per_call(pin_mb, seconds),
         "crba + nonLinearEffects", diff_mb),
        (kind, "M, db/dq, db/dv", per_call(lambda: jac_map(Qd, Vd), seconds), per_call(ca_loop_jac, seconds),
         per_call(pin_jac, seconds), "computeRNEADerivatives", diff_jac),
    ]
    builds = [(kind, t_model, t_dyn, t_mb + t_mb_map, t_jac + t_jac_map, jac.n_instructions(), mb.n_instructions())]
    return rows, builds


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=60, help="states per batch (default 60 = N)")
    parser.add_argument("--seconds", type=float, default=0.05, help="duration of one timing repetition [s]")
    args = parser.parse_args(argv)
    n = args.states
    rows, builds = [], []
    for kind in ("base", "wheel"):
        r, b = bench(kind, n, args.seconds)
        rows += r
        builds += b
    us = 1e6
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"Evaluation, per batch of {n} states [us] (best of 25 repetitions; CasADi {ca.__version__}, "
          f"Pinocchio {pin.__version__}; {os.cpu_count()} CPUs, load average {load:.1f})\n")
    print(f"| robot | outputs | CasADi map({n}), 1 call | CasADi, {n} calls | Pinocchio, {n}-call loop | Pinocchio loop / map | "
          "max abs difference |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for kind, what, t_map, t_loop, t_pin, pin_name, diff in rows:
        print(f"| {kind} | {what} | {t_map * us:.1f} | {t_loop * us:.1f} | {t_pin * us:.1f} ({pin_name}) | "
              f"{t_pin / t_map:.2f} | {diff:.1e} |")
    print("\nBuild [ms]\n")
    print("| robot | build_model | build_dynamics | M, b function + map | derivative function + map | "
          "instructions (derivatives / M, b) |")
    print("|---|---:|---:|---:|---:|---:|")
    for kind, t_model, t_dyn, t_mb, t_jac, n_jac, n_mb in builds:
        print(f"| {kind} | {t_model * 1e3:.1f} | {t_dyn * 1e3:.1f} | {t_mb * 1e3:.1f} | {t_jac * 1e3:.1f} | {n_jac} / {n_mb} |")


if __name__ == "__main__":
    from _report import report  # the script's folder, benchmarks/, is sys.path[0]

    with report("dynamics"):
        main()
