"""The learner's command line: its planner chunk timeout defaults to the worker pool's; the crash hook of tests."""

from __future__ import annotations

import argparse
import inspect
import logging

import pytest

from services.learner.main import add_parser, crash_hook
from services.learner.ports import CRASH_AFTER
from services.planner.dispatcher import CHUNK_TIMEOUT_S, WorkerPool
from shared.errors import InvalidInput


def test_the_plan_timeout_defaults_to_the_pools_and_can_be_set() -> None:
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(), "learner")
    assert parser.parse_args(["learner"]).plan_timeout == CHUNK_TIMEOUT_S
    assert inspect.signature(WorkerPool).parameters["timeout_s"].default == CHUNK_TIMEOUT_S
    assert parser.parse_args(["learner", "--plan-timeout", "7.5"]).plan_timeout == 7.5


def test_the_crash_hook_is_only_the_environments_and_says_so(caplog: pytest.LogCaptureFixture) -> None:
    assert crash_hook({}) is None and crash_hook({CRASH_AFTER: ""}) is None
    with caplog.at_level(logging.WARNING):
        assert crash_hook({CRASH_AFTER: "close"}) == "close"
    assert "kills itself after logging every close event" in caplog.text  # a fleet's log shows it at start
    with pytest.raises(InvalidInput) as err:
        crash_hook({CRASH_AFTER: "clsoe"})
    assert err.value.field == CRASH_AFTER and "released" in (err.value.expected or "")
