"""The ``ernie-rws`` command line. Each subcommand lives in its own module with a ``register``."""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import ErnieError

# optional dependencies, by the extra of pyproject.toml that installs them
EXTRAS = {"mujoco": "sim", "scipy": "sim", "proxsuite": "sim"}
# subcommand modules, in the order of the pipeline
COMMANDS = ("urdf", "variants", "optimize", "parametric", "codesign", "demo", "sweep", "search", "chains", "figures", "reproduce", "report",
            "convergence", "phases", "touchdown", "store", "simulate", "play", "plot")
# a command whose module has another name (two modules of one name are not allowed: studies/reporting/report.py)
MODULES = {"report": "documents"}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or of ``only`` (then a command imports just its own module: the
    others' registrations import the studies, and with them dask and pandas)."""
    parser = argparse.ArgumentParser(prog="ernie-rws", description="Energy-optimal gaits of the biped ERNIE, with and without a reaction wheel.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS if only not in COMMANDS else (only,):
        module_name = MODULES.get(name, name)
        try:
            module = importlib.import_module(f".{module_name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{module_name}":
                continue  # not written yet
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    args = build_parser(command).parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except ErnieError as exc:
        print(f"ernie-rws {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        missing = (exc.name or "").split(".")[0]
        if missing not in EXTRAS:
            raise
        extra = EXTRAS[missing]
        print(f"ernie-rws {args.command}: error: this command needs '{missing}', from the '{extra}' extra: "
              f"pip install 'ernie-rws[{extra}]' (in a checkout: pip install -e '.[{extra}]')", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
