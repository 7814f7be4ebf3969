"""The learner's command line: its planner chunk timeout defaults to the worker pool's."""

from __future__ import annotations

import argparse
import inspect

from services.learner.main import add_parser
from services.planner.dispatcher import CHUNK_TIMEOUT_S, WorkerPool


def test_the_plan_timeout_defaults_to_the_pools_and_can_be_set() -> None:
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(), "learner")
    assert parser.parse_args(["learner"]).plan_timeout == CHUNK_TIMEOUT_S
    assert inspect.signature(WorkerPool).parameters["timeout_s"].default == CHUNK_TIMEOUT_S
    assert parser.parse_args(["learner", "--plan-timeout", "7.5"]).plan_timeout == 7.5
