"""The optimal gaits walked in MuJoCo under a feedback controller (an independent engine with soft contact).

- :mod:`.plant`: the MuJoCo model built from the optimiser's URDF text, the ground as mocap tiles;
- :mod:`.reference`: the gait as virtual constraints of the phase theta = x_h - x_stance foot;
- :mod:`.controller`: computed torque on those constraints, post-impact correction, event-based push-off,
  the wheel's modes (follow the plan, phase-rate feedback, balance);
- :mod:`.qp`: the whole-body QP controller on the same reference (the stance foot's force in its friction cone);
- :mod:`.run`: the hybrid loop (located touchdowns, leg swap, pushes, terrain, model errors, fall criteria);
- :mod:`.measure`: the per-gait table (speed, c_et of eqs. 12-14 from simulated torques and rates, peaks, effort);
- :mod:`.stability`: the stride map's fixed point (Newton) and Floquet multipliers at two step sizes;
- :mod:`.robustness`: sweeps of steps, pushes, rough terrain and model errors, every trial in a resumable store;
- :mod:`.replay`: the simulated walk played back beside its plan (meshcat);
- :mod:`.stability_report`: the "Stability and robustness" section (walks, Floquet) and its figure;
- :mod:`.robustness_report`: the section "Does the wheel make walking more robust?" from a trial store.

The optimiser never imports this package.
"""
