"""Bad problem input is refused with a clear error, before any solve."""

from __future__ import annotations

import math

import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError, ErnieError


@pytest.mark.parametrize(
    "fields, names",
    [
        (dict(speed=0.2, step_length=0.5), ["speed/step_length", "at most one"]),
        (dict(robot="wheel", added_mass=-1.0), ["added_mass", "-1.0", "> 0"]),
        (dict(robot="point-mass", added_mass=-0.5), ["added_mass", "-0.5", ">= 0"]),
        (dict(knee_flex=95.0), ["knee_flex", "95.0", "[0, 90]"]),
        (dict(knee_flex=-1.0), ["knee_flex", "-1.0", "[0, 90]"]),
        (dict(N=2), ["N", "2", ">= 3"]),
        (dict(robot="hexapod"), ["robot", "hexapod", "base", "point-mass", "wheel"]),
        (dict(eta_neg_wheel=1.5), ["eta_neg_wheel", "1.5", "[0, 1]"]),
        (dict(speed=math.nan), ["speed", "nan"]),
        (dict(mu=0.0), ["mu", "> 0"]),
        (dict(h_min=0.1, h_max=0.05), ["h_min/h_max", "h_min < h_max"]),
    ],
)
def test_bad_problem_input_is_refused_naming_the_field(fields, names):
    """Each invalid configuration raises ConfigError whose message names field, value and what is allowed."""
    with pytest.raises(ConfigError) as info:
        ProblemConfig(**fields)
    assert isinstance(info.value, ErnieError)
    for text in names:
        assert text in str(info.value)


def test_bad_input_fails_before_any_solve(monkeypatch):
    """The CLI refuses conflicting options without building a solver."""
    import ernie_rws.solve.solver as solve

    monkeypatch.setattr(solve, "build_solver", lambda *a, **k: pytest.fail("a solver was built"))
    from ernie_rws.cli import main

    assert main(["optimize", "--robot", "wheel", "--wheel-mass", "-3", "--speed", "0.2"]) == 2
    with pytest.raises(SystemExit):
        main(["optimize", "--speed", "0.2", "--step-length", "0.5"])


def test_config_key_changes_with_every_field():
    """The store key is a hash of the full configuration."""
    base = ProblemConfig()
    assert base.key() == ProblemConfig().key()
    assert base.key() != base.replace(eta_neg_wheel=0.5).key()
    assert base.key() != base.replace(ipopt=(("max_iter", 10),)).key()
    assert ProblemConfig.from_dict(base.to_dict()) == base


def test_unknown_configuration_keys_are_refused():
    """A gait file or store row with a misspelt key does not load silently."""
    with pytest.raises(ConfigError, match="speeed"):
        ProblemConfig.from_dict({"speeed": 0.2})
