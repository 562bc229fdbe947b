"""Writes the notebooks from the cells below (no outputs are committed). Run: python notebooks/make_notebooks.py"""

from pathlib import Path

import nbformat as nbf

HERE = Path(__file__).parent
QUICK = """import os
# ERNIE_RWS_QUICK=1 (set by the test suite) shrinks the problems so that the notebook runs in CI
QUICK = os.environ.get("ERNIE_RWS_QUICK") == "1"
N = 25 if QUICK else 60  # waypoints of the half step"""

NOTEBOOKS = {
    "01_model.ipynb": [
        ("md", "# 01 - The model: URDF, variants, Pinocchio, CasADi dynamics\n\nERNIE is described in URDF "
               "(`robots/ernie.urdf`, Table I of the paper); the reaction-wheel and point-mass variants are generated "
               "from it. Pinocchio builds the model with a planar floating base at the hip; the dynamics layer gives "
               "CasADi functions of M(q), the bias C(q, v) v + G(q) and the foot kinematics."),
        ("code", "from ernie_rws import build_model, robot_urdf\nfrom ernie_rws.dynamics import build_dynamics, available_backends\n"
                 "import numpy as np, pinocchio as pin\nprint(robot_urdf('wheel', 10.0)[:600])"),
        ("md", "## The variants\nThe base biped, a 10 kg point mass at the hip, and a 10 kg reaction wheel (all mass at r = 0.1 m)."),
        ("code", "for kind in ('base', 'point-mass', 'wheel'):\n    m = build_model(kind=kind, mass=10.0)\n"
                 "    print(f'{kind:11s} mass {m.total_mass:5.1f} kg  nv {m.nv}  coordinates {m.coordinate_names}')\n"
                 "    print(f'{\"\":11s} actuators {m.actuator_names}, gear ratios {m.reductions}')"),
        ("md", "## q = 0: torso upright, legs straight down, feet 0.72 m below the hip"),
        ("code", "robot = build_model(kind='wheel')\nprint(robot.foot_positions(robot.neutral()))"),
        ("md", "## CasADi dynamics against Pinocchio's C++ algorithms\nBackends here: the pure-CasADi RNEA over the "
               "Pinocchio model, or `pinocchio.casadi` where it is installed (conda)."),
        ("code", "print(available_backends())\ndyn = build_dynamics(robot)\nrng = np.random.default_rng(0)\n"
                 "q, v = rng.uniform(-1, 1, robot.nv), rng.uniform(-2, 2, robot.nv)\n"
                 "qp, data = robot.to_pinocchio_q(q), robot.model.createData()\n"
                 "M_pin = pin.crba(robot.model, data, qp); M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T\n"
                 "print('max |M - crba|           =', np.abs(np.array(dyn.mass_matrix(q)) - M_pin).max())\n"
                 "print('max |b - nonLinearEffects| =', np.abs(np.array(dyn.bias(q, v)).ravel() - pin.nonLinearEffects(robot.model, data, qp, v)).max())\n"
                 "assert np.allclose(np.array(dyn.mass_matrix(q)), M_pin, atol=1e-10)"),
        ("md", "The wheel adds m r^2 = 0.1 kg m^2 on the pitch and wheel entries of M:"),
        ("code", "print(np.array(dyn.mass_matrix(np.zeros(robot.nv)))[[2, 7]][:, [2, 7]])"),
    ],
    "02_one_gait.ipynb": [
        ("md", "# 02 - One energy-optimal gait\n\nThe 10 kg reaction-wheel biped with 100 % regeneration at normalized "
               "speed 0.18 (Fig. 6 of the paper): optimise, check, plot, play."),
        ("code", QUICK),
        ("code", "from ernie_rws import ProblemConfig\nfrom ernie_rws.solve import solve_gait\n"
                 "config = ProblemConfig(robot='wheel', added_mass=10.0, eta_neg_wheel=1.0, speed=0.18, N=N)\n"
                 "result = solve_gait(config, progress=print)\nprint(result)\nassert result.is_optimal(), result.status"),
        ("md", "## An independent check\nEvery constraint recomputed with numeric Pinocchio (largest violation of each):"),
        ("code", "from ernie_rws.verify.recheck import check_gait\nreport = check_gait(result)\n"
                 "for name, value in report.items():\n    print(f'{name:28s} {value:.2e}')\nassert max(report.values()) < 1e-5"),
        ("md", "## Plots: positions, velocities and torques (Fig. 6 style), contact forces, motor power"),
        ("code", "%matplotlib inline\nfrom ernie_rws.plots import plot_gait, plot_contact_forces, plot_power\n"
                 "plot_gait(result);\nplot_contact_forces(result);\nplot_power(result);"),
        ("md", "## Playback\nA self-contained HTML scene (meshcat); `ernie_rws.playback.play_gaits` serves it live instead."),
        ("code", "from ernie_rws.playback import show_gaits\nshow_gaits([result], steps=4)"),
    ],
    "03_studies.ipynb": [
        ("md", "# 03 - A small study: what does the wheel do to the cost of transport?\n\nA speed sweep with "
               "continuation for a 10 kg point mass and a 10 kg wheel (100 % regeneration), solved into a "
               "resumable results store."),
        ("code", QUICK),
        ("code", "import tempfile\nfrom ernie_rws import ProblemConfig\nfrom ernie_rws.studies import ResultStore, run_chains\n"
                 "from ernie_rws.studies.study import Case, Study\nfrom ernie_rws.studies.execution.continuation import continuation_chain\n"
                 "speeds = (0.16, 0.2) if QUICK else (0.12, 0.15, 0.18, 0.21, 0.24, 0.27)\n"
                 "study = Study('wheel-vs-mass', 'speed', speeds, (\n"
                 "    Case('10 kg point mass', ProblemConfig(robot='point-mass', N=N)),\n"
                 "    Case('10 kg RWS', ProblemConfig(robot='wheel', eta_neg_wheel=1.0, N=N), baseline='10 kg point mass')))\n"
                 "store = ResultStore(tempfile.mkdtemp())\n"
                 "report = run_chains(study.chains(), store, solve_chain=continuation_chain, workers=1, progress=False)\nprint(report)"),
        ("md", "## The results table (one row per configuration, infeasible points with their status and no cost)"),
        ("code", "table = store.table()\ntable[['config.robot', 'config.speed', 'status', 'cost_of_transport', 'step_length', 'n_attempts']]"),
        ("md", "## The wheel's effect: % reduction of c_et against the point mass at the same speed"),
        ("code", "%matplotlib inline\nimport matplotlib.pyplot as plt\n"
                 "pm = [store.get(study.config(study.case('10 kg point mass'), s)) for s in speeds]\n"
                 "rw = [store.get(study.config(study.case('10 kg RWS'), s)) for s in speeds]\n"
                 "reduction = [100 * (1 - w.cost_of_transport / p.cost_of_transport) if (w and p) else float('nan') for p, w in zip(pm, rw)]\n"
                 "fig, ax = plt.subplots()\nax.plot(speeds, reduction, 'o-')\n"
                 "ax.set_xlabel('normalized speed $v / \\\\sqrt{g l}$'); ax.set_ylabel('c_et reduction [%]')\nprint(reduction)"),
        ("md", "Re-running the study resumes from the store: nothing is solved twice."),
        ("code", "again = run_chains(study.chains(), store, solve_chain=continuation_chain, workers=1, progress=False)\n"
                 "print(again.n_solved, 'points solved on the second run')\nassert again.n_solved == 0"),
    ],
    "04_simulation.ipynb": [
        ("md", "# 04 - The optimal gait walked in MuJoCo\n\nThe 10 kg reaction-wheel gait at its optimal speed, walked in an "
               "independent engine with soft contact (MuJoCo, built from the same URDF text) under a hybrid-zero-dynamics "
               "controller: virtual constraints indexed by the hip's position over the stance foot, computed torque, a "
               "post-impact correction and an event-based push-off. See `ernie_rws/simulate/controller.py` for why this "
               "controller, and `docs/reproduction/stability.md` for the full tables."),
        ("code", QUICK + "\nHALF_STEPS = 20 if QUICK else 50"),
        ("code", "from ernie_rws import ProblemConfig\nfrom ernie_rws.solve import solve_gait\n"
                 "gait = solve_gait(ProblemConfig(robot='wheel', added_mass=10.0, eta_neg_wheel=1.0, speed=None))\n"
                 "assert gait.is_optimal(), gait.status\nprint(gait.summary()['speed'], gait.cost_of_transport)"),
        ("md", "## The model equals Pinocchio's\nMass matrix and bias at a random state, MuJoCo against the optimiser's model:"),
        ("code", "import numpy as np, pinocchio as pin\nfrom ernie_rws.model import build_model\nfrom ernie_rws.simulate.plant import build_mujoco\n"
                 "robot = build_model(gait.urdf); sim = build_mujoco(robot)\nrng = np.random.default_rng(0)\n"
                 "q, v = rng.uniform(-1, 1, robot.nv), rng.uniform(-2, 2, robot.nv)\nsim.set_state(q, v)\n"
                 "data = robot.model.createData(); qp = robot.to_pinocchio_q(q)\n"
                 "M = pin.crba(robot.model, data, qp); M = np.triu(M) + np.triu(M, 1).T\n"
                 "print('max |M_mujoco - M_pinocchio| =', np.abs(sim.mass_matrix() - M).max())\n"
                 "print('max |bias difference|       =', np.abs(sim.bias() - pin.nonLinearEffects(robot.model, data, qp, v)).max())\n"
                 "assert np.allclose(sim.mass_matrix(), M, atol=1e-8)"),
        ("md", "## Walk it: the measurement table\nSpeed, the energy of eqs. (12)-(14) from the simulated torques and rates "
               "(beside the optimiser's value with both rate rules), peaks against Table I's limits, feedback effort."),
        ("code", "from ernie_rws.simulate.measure import simulate_gait\n"
                 "m, walker, log = simulate_gait(gait, HALF_STEPS)\nprint(m.table())\n"
                 "assert not m.fell and abs(m.mean_speed / m.planned_speed - 1) < 0.05"),
        ("md", "## The wheel's help\nThe same gait with the wheel only following its planned rate, and with the wheel "
               "balancing the body's angular momentum about the stance foot:"),
        ("code", "m_plan, _, log_plan = simulate_gait(gait, HALF_STEPS, wheel_mode='plan')\nprint(m_plan.table())\n"
                 "m_bal, _, log_bal = simulate_gait(gait, HALF_STEPS, wheel_mode='balance')\nprint(m_bal.table())\n"
                 "print(f'wheel motor energy per half step: plan {log_plan.wheel_energy / HALF_STEPS:.2f} J, '\n"
                 "      f'balancing {log_bal.wheel_energy / HALF_STEPS:.2f} J')"),
        ("md", "## Playback: the simulated walk in front, the plan behind"),
        ("code", "from ernie_rws.playback import show_gaits\nfrom ernie_rws.simulate.replay import simulation_results\n"
                 "show_gaits(simulation_results(gait, walker, log), steps=1, labels=['simulated (MuJoCo)', 'plan'])"),
        ("md", "## Survival curves: does the wheel make walking more robust?\n"
               "Every trial of a grid of disturbances (rough terrain, steps) with its outcome and failure mode, in a resumable "
               "store. Full mode reads the committed run of the issue's full grids (`docs/reproduction/robustness_full/`: "
               "`ernie-rws simulate GAITS --robustness --store DIR`, steps every 1 mm, 100 rough terrains per sigma, pushes "
               "every 0.5 N s at five phases, the model errors); quick mode walks a tiny sweep of this notebook's gait."),
        ("code", "from pathlib import Path\nfrom ernie_rws.simulate.robustness import SweepPlan, TrialStore, run_sweep, survival\n"
                 "from ernie_rws.simulate.robustness_report import survival_figure\n"
                 "committed = Path('..') / 'docs' / 'reproduction' / 'robustness_full'\n"
                 "if QUICK or not (committed / 'trials.jsonl').exists():\n"
                 "    import tempfile\n"
                 "    plan = SweepPlan(step_heights=(0.0, 0.01), rough_sigmas=(0.005,), rough_seeds=2, rough_half_steps=3,\n"
                 "                     kinds=('step_down', 'step_up', 'rough'), settle=4, survive=2)\n"
                 "    store = run_sweep({'wheel': gait}, plan, tempfile.mkdtemp(), progress=lambda *_: None)\n"
                 "else:\n    store = TrialStore(committed)\n"
                 "for label, controller in store.cases():\n"
                 "    for sigma in sorted({r['magnitude'] for r in store.of_case(label, controller) if r['kind'] == 'rough'}):\n"
                 "        s = survival(store.of_case(label, controller), sigma)\n"
                 "        print(f'{label} {controller}: sigma {1e3 * sigma:.0f} mm: {s.k}/{s.n} survived, 95 % CI {s.ci[0]:.2f}-{s.ci[1]:.2f}')\n"
                 "survival_figure(store);"),
        ("md", "## Floquet multipliers of the stride map (full mode only: a few minutes each)\n"
               "By Newton and central differences, and by least-squares fits of the stride map over random perturbations "
               "(the estimate that still holds where the map jumps at the impacts)."),
        ("code", "if not QUICK:\n    from ernie_rws.simulate.stability import floquet_multipliers, regression_multipliers\n"
                 "    f = floquet_multipliers(gait)\n"
                 "    print('max |multiplier| =', f.max_modulus, '(steps / 4:', f.max_modulus_fine, ') spread', f.spread,\n"
                 "          ' Newton residual', f.residual)\n"
                 "    print(np.round(f.multipliers, 3))\n"
                 "    r = regression_multipliers(gait)\n"
                 "    for fit in r.fits:\n"
                 "        print(f'fit at {fit.scale:g} x steps: max |multiplier| {fit.max_modulus:.3f} '\n"
                 "              f'(95 % {fit.modulus_ci[0]:.3f}-{fit.modulus_ci[1]:.3f}), R^2 {fit.r2_all:.3f}')"),
    ],
}


def main() -> None:
    for name, cells in NOTEBOOKS.items():
        nb = nbf.v4.new_notebook()
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nb.cells = [nbf.v4.new_markdown_cell(src) if kind == "md" else nbf.v4.new_code_cell(src) for kind, src in cells]
        nbf.write(nb, HERE / name)


if __name__ == "__main__":
    main()
