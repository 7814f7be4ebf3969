"""``prefleet backup``: a consistent copy of a data folder's database while the fleet runs
(:func:`services.spec_store.backup.backup`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from services.spec_store.backup import backup


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("backup", help=help_text)
    p.add_argument("--data-dir", type=Path, default=Path(".prefleet"), help="the data folder (of prefleet up)")
    p.add_argument("--to", type=Path, required=True, help="the backup file to write (must not exist yet)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    copied = backup(args.data_dir, args.to)
    print(f"backed up {args.data_dir / 'prefleet.sqlite3'} to {args.to}: {copied.summary()}")
    return 0
