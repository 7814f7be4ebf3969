"""``prefleet up`` says what each of its options does, and the README says how to run a second fleet.

A fleet manager's first command is ``./dev run``; on a machine where another fleet runs (a second
checkout, a test run), it has to choose other ports and another data folder. The README named no
option of ``./dev run`` at all, and ``--site`` had no help, which reads as "the site to load".
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from services.cli import build_parser

README = Path(__file__).resolve().parents[3] / "README.md"
SECOND_FLEET = ("--port", "--http-port", "--metrics-base", "--data-dir")


def up_parser() -> argparse.ArgumentParser:
    sub = next(a for a in build_parser("up")._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["up"]


def test_every_option_of_up_says_what_it_does() -> None:
    options = [a for a in up_parser()._actions if a.option_strings and a.dest != "help"]
    assert {o.option_strings[0] for o in options} >= set(SECOND_FLEET) | {"--site"}
    for o in options:
        assert o.help and o.help != argparse.SUPPRESS, o.option_strings
    site = next(o for o in options if o.dest == "site")
    assert "bus key" in str(site.help) and "warehouse" in str(site.help)  # not which map is loaded


def test_the_readme_shows_how_to_run_a_second_fleet_beside_another() -> None:
    text = README.read_text(encoding="utf-8")
    start = text.index("## What `./dev run` starts")
    section = text[start : text.index("\n## ", start + 1)]
    run = re.search(r"\./dev run (--[a-z-]+ \S+ ?)+", section)
    assert run is not None, "an example ./dev run with options"
    assert all(flag in run.group(0) for flag in SECOND_FLEET), run.group(0)
    assert "--connect tls/127.0.0.1:" in section  # the import commands then name the router's port
    assert ".venv/bin/prefleet" in section  # where the prefleet command is


def test_the_second_fleet_data_folder_of_the_readme_is_kept_out_of_git() -> None:
    # It holds the bus CA's and every service's private key: `git add -A` must not pick it up.
    text = README.read_text(encoding="utf-8")
    folder = re.search(r"\./dev run [^\n]*--data-dir (\S+)", text)
    assert folder is not None
    repo = README.parent
    if shutil.which("git") is None or not (repo / ".git").exists():
        pytest.skip("not a git checkout")
    key = f"{folder.group(1)}/secrets/ca.key"
    check = subprocess.run(["git", "check-ignore", "-q", "--no-index", key], cwd=repo, check=False)
    assert check.returncode == 0, f"{key} is not ignored by .gitignore"


def test_a_sighup_to_up_reaches_the_gateway_alone() -> None:
    """Run as a service, ``up`` passes SIGHUP on to the gateway, which reloads its token file."""
    from services.cli.up import reload_gateway
    from services.launcher import Proc

    waits = (
        "import signal, sys; signal.signal(signal.SIGHUP, lambda *_: sys.exit(7)); print(1, flush=True); signal.pause()"
    )
    procs = []
    for name in ("learner", "gateway"):
        popen = subprocess.Popen([sys.executable, "-c", waits], stdout=subprocess.PIPE)
        assert popen.stdout is not None and popen.stdout.readline() == b"1\n"  # its handler is in place
        procs.append(Proc(name, popen))
    try:
        reload_gateway(procs)
        assert procs[1].popen.wait(timeout=10) == 7
        assert procs[0].popen.poll() is None
    finally:
        for p in procs:
            p.popen.kill()
            p.popen.wait()
