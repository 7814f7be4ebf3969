"""``prefleet restore``: put a backup back as a data folder's database, with no fleet running on
the folder (:func:`services.spec_store.backup.restore`)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from services.runtime import hold_folder
from services.spec_store.backup import restore


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("restore", help=help_text)
    p.add_argument("--from", dest="source", type=Path, required=True, help="a file made by prefleet backup")
    p.add_argument("--data-dir", type=Path, default=Path(".prefleet"), help="the data folder (of prefleet up)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    held: list[int] = []
    try:
        for holder in ("up", "spec_store"):  # neither may start while the database is replaced
            held.append(hold_folder(args.data_dir, "--data-dir", holder, "stop the fleet before restoring"))
        copied = restore(args.source, args.data_dir)
    finally:
        for fd in held:
            os.close(fd)
    print(f"restored {args.source} as {args.data_dir / 'prefleet.sqlite3'}: {copied.summary()}")
    if copied.kept is not None:
        print(f"  the database it replaced is kept as {copied.kept}")
    return 0
