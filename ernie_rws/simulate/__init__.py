"""The optimal gaits walked in MuJoCo under a feedback controller (an independent engine with soft contact).

- :mod:`.model`: the MuJoCo model built from the optimiser's URDF text;
- :mod:`.reference`: the gait as virtual constraints of the phase theta = x_h - x_stance foot;
- :mod:`.controller`: computed torque on those constraints, post-impact correction, event-based push-off;
- :mod:`.run`: the hybrid loop (touchdowns, leg swap, pushes, terrain steps);
- :mod:`.measure`: the per-gait table (speed, c_et of eqs. 12-14 from simulated torques and rates, peaks, effort);
- :mod:`.stability`: Floquet multipliers of the stride map by central differences;
- :mod:`.robustness`: push, step and mass-error margins by bisection;
- :mod:`.report`: the "Stability and robustness" section and its figures.

The optimiser never imports this package.
"""
