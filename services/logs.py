"""How every prefleet process logs: ``--log-level`` and ``--log-format`` (text, or JSON lines).

Text is one line per record, ``<time> <logger> <LEVEL> <message>``. JSON is one object per line
for a log shipper: ``time`` (UTC, ISO 8601 with milliseconds), ``level``, ``logger``,
``message``, ``pid`` and, for an error with a traceback, ``exception``. uvicorn's own records go
through the same handler. ``PREFLEET_LOG_FORMAT`` sets the default format, so a supervisor's
children log as it does.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
from datetime import UTC, datetime

LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")
FORMATS = ("text", "json")
FORMAT_ENV = "PREFLEET_LOG_FORMAT"
TEXT = "%(asctime)s %(name)s %(levelname)s %(message)s"


def log_level(text: str) -> str:
    """``--log-level``'s value, any case; another is refused naming the levels."""
    level = text.strip().upper()
    if level not in LEVELS:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(LEVELS)}, got {text!r}")
    return level


def default_format() -> str:
    fmt = os.environ.get(FORMAT_ENV, "text").strip().lower()
    return fmt if fmt in FORMATS else "text"


def add_log_arguments(p: argparse.ArgumentParser, *, every_process: bool = False) -> None:
    """``--log-level`` and ``--log-format``; ``every_process``: a supervisor's, passed to its children."""
    also = ", for every process" if every_process else ""
    p.add_argument("--log-level", type=log_level, default="INFO", help=f"{', '.join(LEVELS)} (any case){also}")
    p.add_argument(
        "--log-format",
        choices=FORMATS,
        default=default_format(),
        help=f"text, or json: one JSON object per line (default: ${FORMAT_ENV}, else text){also}",
    )


class JsonLines(logging.Formatter):
    """One JSON object per record (the module's fields); never more than one line."""

    def format(self, record: logging.LogRecord) -> str:
        doc: dict[str, object] = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
            "pid": record.process,
        }
        if record.exc_info:
            doc["exception"] = self.formatException(record.exc_info)
        return json.dumps(doc, ensure_ascii=False, default=str)


def setup_logging(level: str, fmt: str = "text") -> None:
    """Log at ``level`` in ``fmt`` (``text`` or ``json``) on stderr; called once per process."""
    handler = logging.StreamHandler()
    handler.setFormatter(JsonLines() if fmt == "json" else logging.Formatter(TEXT))
    logging.basicConfig(level=level.upper(), handlers=[handler])


def error_line(message: str, fmt: str) -> str:
    """A command's last line, ``message``, in the process's log format (JSON: an ERROR record)."""
    if fmt != "json":
        return message
    record = logging.LogRecord("prefleet", logging.ERROR, __file__, 0, message, None, None)
    return JsonLines().format(record)


def message_of(line: str) -> str:
    """The message of a log line in either format (a JSON line's ``message``, a text line as it is)."""
    if line.startswith("{"):
        try:
            doc = json.loads(line)
        except json.JSONDecodeError:
            return line
        message = doc.get("message") if isinstance(doc, dict) else None
        if isinstance(message, str):
            return message
    return line
