"""Log levels and formats of every process: a bad level is one line, JSON logs are one object per line."""

from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys

import pytest

from services.logs import JsonLines, add_log_arguments, error_line, log_level, message_of
from tests.ports import free_port


def test_a_level_is_read_in_any_case_and_another_is_refused_naming_the_levels() -> None:
    assert log_level(" warning ") == "WARNING"
    with pytest.raises(argparse.ArgumentTypeError, match="expected one of DEBUG, INFO, WARNING, ERROR, got 'LOUD'"):
        log_level("LOUD")


def test_the_format_defaults_to_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    for env, want in (("json", "json"), ("JSON", "json"), ("xml", "text"), (None, "text")):
        if env is None:
            monkeypatch.delenv("PREFLEET_LOG_FORMAT", raising=False)
        else:
            monkeypatch.setenv("PREFLEET_LOG_FORMAT", env)
        p = argparse.ArgumentParser()
        add_log_arguments(p)
        assert p.parse_args([]).log_format == want, env


def test_a_json_record_is_one_line_with_its_fields_and_traceback() -> None:
    try:
        raise ValueError("bad\nvalue")
    except ValueError:
        record = logging.LogRecord("prefleet.x", logging.ERROR, __file__, 1, "failed %s", ("één",), sys.exc_info())
    line = JsonLines().format(record)
    assert "\n" not in line
    doc = json.loads(line)
    assert doc["level"] == "ERROR" and doc["logger"] == "prefleet.x" and doc["message"] == "failed één"
    assert doc["time"].endswith("+00:00") and isinstance(doc["pid"], int)
    assert "ValueError: bad\nvalue" in doc["exception"]


def test_a_line_s_message_is_read_in_either_format() -> None:
    assert message_of(error_line("prefleet: error: x", "json")) == "prefleet: error: x"
    assert message_of("2026-01-01 prefleet INFO up") == "2026-01-01 prefleet INFO up"
    assert message_of("{not json") == "{not json"
    assert message_of('{"a": 1}') == '{"a": 1}'


def test_a_service_logging_json_writes_only_json_lines_its_error_among_them() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    argv = [sys.executable, "-m", "services.cli", "gateway", "--port", str(free_port()), "--connect", endpoint]
    done = subprocess.run([*argv, "--log-format", "json"], check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    docs = [json.loads(line) for line in done.stderr.splitlines() if line.strip()]  # every line is JSON
    assert any(d["level"] == "WARNING" and "development mode" in d["message"] for d in docs), docs
    errors = [d for d in docs if d["level"] == "ERROR"]
    assert len(errors) == 1 and errors[0]["message"].startswith("prefleet: error:") and endpoint in errors[0]["message"]


def test_a_bad_level_is_one_line_not_a_traceback() -> None:
    argv = [sys.executable, "-m", "services.cli", "spec-store", "--log-level", "LOUD"]
    done = subprocess.run(argv, check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "argument --log-level: expected one of DEBUG, INFO, WARNING, ERROR, got 'LOUD'" in done.stderr
