"""The ``prefleet`` command line.

Each command lives in its own module, imported only when that command runs: a service process
loads its own code, not every other service's (a planner worker has no use for FastAPI, the
gateway none for the LP solver), which keeps every process of the fleet small.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from services.logs import error_line
from shared.errors import PrefleetError

COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("services.cli.demo", "plan sample tasks on the bundled warehouse (or the Nav2 depot)"),
    "spec-store": ("services.spec_store.main", "run the spec store (SQLite) on the bus"),
    "planner": ("services.planner.main", "run one planner worker"),
    "learner": ("services.learner.main", "run the learner (learning sessions, robot paths)"),
    "gateway": ("services.gateway.main", "run the HTTP gateway"),
    "robots": ("services.robots.main", "run simulated robots that record their path updates"),
    "router": ("services.cli.router", "run a Zenoh router"),
    "secrets": ("services.cli.secrets", "generate or rotate the bus' certificates and passwords"),
    "up": ("services.cli.up", "bring up the whole fleet on this machine"),
    "experiment": ("services.cli.experiment", "run the thesis' simulated experiments"),
    "learn": ("services.cli.learn", "simulate probabilistic learning on a candidate file (.npz)"),
    "import": ("services.cli.imports", "store a site's own map (and rules) in the fleet"),
    "backup": ("services.cli.backup", "copy a data folder's database, consistent while the fleet runs"),
    "restore": ("services.cli.restore", "put a backup back as a data folder's database (the fleet stopped)"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported (every module when it is None)."""
    parser = argparse.ArgumentParser(prog="prefleet", description="Learn traffic-rule weights for a robot fleet.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        if command is None or name == command:
            importlib.import_module(module).add_parser(sub, help_text)
        else:
            sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in args_in if not a.startswith("-")), None)
    parser = build_parser(command if command in COMMANDS else None)
    args = parser.parse_args(args_in)
    try:
        code: int = args.run(args)
    except PrefleetError as exc:
        print(error_line(f"prefleet: error: {exc.message}", getattr(args, "log_format", "text")), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # its reader went away (`prefleet secrets init ... | head -1`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # the exit's flush goes nowhere
        return 141  # as a shell reports a command ended by SIGPIPE
    return code


if __name__ == "__main__":
    raise SystemExit(main())
