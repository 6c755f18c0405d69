"""Measuring another checkout beside this one (``--baseline DIR`` of the benchmarks).

The benchmark file itself runs under ``DIR/.venv/bin/python``, so it imports that checkout's reglab;
what it measured comes back as JSON on its stdout.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any


def baseline_python(checkout: Path, tool: str) -> Path:
    """``checkout``'s interpreter; the tool exits saying what to do when the checkout has none."""
    python = checkout / ".venv" / "bin" / "python"
    if not python.exists():
        sys.exit(f"{tool}: --baseline {checkout} has no .venv/bin/python; install that checkout first")
    return python


def measured_there(python: Path, script: str, args: list[str], tool: str) -> Any:
    """``script`` run once by ``python`` with ``args``: the JSON it printed."""
    done = subprocess.run([str(python), script, *args], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{tool}: the baseline failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout)
