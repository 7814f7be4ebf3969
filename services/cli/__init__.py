"""The ``prefleet`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from services.cli import demo, experiment, learn, router, secrets, up
from services.gateway import main as gateway_main
from services.learner import main as learner_main
from services.planner import main as planner_main
from services.robots import main as robots_main
from services.spec_store import main as spec_store_main
from shared.errors import PrefleetError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="prefleet", description="Learn traffic-rule weights for a robot fleet.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo.add_parser(sub)
    spec_store_main.add_parser(sub)
    planner_main.add_parser(sub)
    learner_main.add_parser(sub)
    gateway_main.add_parser(sub)
    robots_main.add_parser(sub)
    router.add_parser(sub)
    secrets.add_parser(sub)
    up.add_parser(sub)
    experiment.add_parser(sub)
    learn.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.run(args)
    except PrefleetError as exc:
        print(f"prefleet: error: {exc.message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return code


if __name__ == "__main__":
    raise SystemExit(main())
