"""One family of errors: every deliberate error is an ErnieError that names the field, its value and what is allowed."""

from __future__ import annotations

import pinocchio as pin
import pytest

from ernie_rws import codegen, errors
from ernie_rws.config import ProblemConfig
from ernie_rws.dynamics.rnea_casadi import CasadiRBD


def test_every_error_class_lives_in_errors_and_derives_from_the_base():
    """PlotError, PlaybackError, DynamicsError, CompileError and the others are ErnieErrors defined in errors.py."""
    from ernie_rws import plots
    from ernie_rws.playback import scene

    for cls in (errors.PlotError, errors.PlaybackError, errors.DynamicsError, errors.CompileError, errors.ConfigError,
                errors.GaitFileError, errors.SolveError, errors.StoreError, errors.RobotDescriptionError, errors.ChainError,
                errors.ClusterError):
        assert issubclass(cls, errors.ErnieError) and cls.__module__ == "ernie_rws.errors"
    from ernie_rws.studies.execution import runner as execution

    assert plots.PlotError is errors.PlotError and scene.PlaybackError is errors.PlaybackError
    assert execution.ChainError is errors.ChainError


def test_a_configuration_of_another_structure_is_refused_by_a_built_solver():
    """GaitSolver.solve names the configuration and says what it accepts (a ConfigError, which the CLI reports)."""
    from ernie_rws.solve import build_solver

    solver = build_solver(ProblemConfig(robot="point-mass", N=8), compiled=False)
    with pytest.raises(errors.ConfigError, match="problem structure"):
        solver.solve(ProblemConfig(robot="point-mass", N=9))


def test_an_unsupported_joint_is_a_dynamics_error():
    """The CasADi dynamics refuse a joint type they cannot evaluate, naming it and listing the supported ones."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(errors.DynamicsError, match="JointModelSpherical.*supported"):
        CasadiRBD(model)


def test_a_failing_compiler_is_a_compile_error(monkeypatch, tmp_path):
    """A C compiler that fails on the generated code raises CompileError with its output, and caches nothing."""
    from ernie_rws.dynamics import build_dynamics
    from ernie_rws.model import build_model
    from ernie_rws.transcription import build_transcription

    monkeypatch.setenv("ERNIE_RWS_CACHE", str(tmp_path))
    monkeypatch.setattr(codegen, "compiler", lambda: "/bin/false")
    cfg = ProblemConfig(robot="base", N=4)
    robot = build_model()
    tr = build_transcription(cfg, robot, build_dynamics(robot))
    with pytest.raises(errors.CompileError, match="failed on the generated NLP code"):
        codegen.compiled_library(tr.nlp)
    assert not list(tmp_path.glob("*.so"))
