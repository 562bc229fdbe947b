"""A command whose optional dependency is missing says which extra installs it, without a traceback."""

from __future__ import annotations

import sys

import pytest

from ernie_rws.cli import main

from factories import synthetic_gait


def test_simulate_without_mujoco_names_the_sim_extra_and_exits_nonzero(tmp_path, capsys, monkeypatch):
    """With mujoco not importable, `ernie-rws simulate GAIT` prints one line naming the 'sim' extra and returns 3."""
    from ernie_rws.result import save_gait

    gait = save_gait(synthetic_gait("wheel"), tmp_path / "g.npz")
    for name in [m for m in sys.modules if m == "mujoco" or m.startswith("mujoco.") or m.startswith("ernie_rws.simulate")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco -> ModuleNotFoundError
    code = main(["simulate", str(gait), "--steps", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert len(err) == 1 and "'mujoco'" in err[0] and "ernie-rws[sim]" in err[0]


def test_other_missing_modules_still_raise(monkeypatch):
    """A missing module that no extra provides is a bug, not a set-up step: it is not swallowed."""
    import ernie_rws.cli as cli

    def broken(args):
        raise ModuleNotFoundError("No module named 'nonexistent_dep'", name="nonexistent_dep")

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda only=None: parser)
    args = parser.parse_args(["urdf"])
    monkeypatch.setattr(args, "run", broken, raising=False)
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    with pytest.raises(ModuleNotFoundError):
        cli.main(["urdf"])


def test_optimize_imports_neither_the_studies_nor_dask_pandas_matplotlib():
    """`ernie-rws optimize` registers only its own subcommand: a fresh interpreter that parses an optimize
    command line has not imported dask, pandas, matplotlib, mujoco or the studies."""
    import subprocess

    code = ("import sys\nfrom ernie_rws.cli import build_parser\n"
            "build_parser('optimize').parse_args(['optimize', '--robot', 'wheel'])\n"
            "print([m for m in ('dask', 'pandas', 'matplotlib', 'mujoco', 'ernie_rws.studies') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
