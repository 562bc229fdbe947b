"""The studies of design: the cost of transport's sensitivities to the wheel's parameters from an optimum's
multipliers (:mod:`~ernie_rws.studies.design.parametric`), and the wheel a designer should build, its
parameters chosen with the gait (:mod:`~ernie_rws.studies.design.codesign`)."""
