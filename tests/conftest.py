"""Shared fixtures: labs and runs are built once per session (a run of the pendulum takes ~0.15 s)."""

from __future__ import annotations

import functools

import pytest

import reglab
from reglab.cli.commands import main


@functools.cache
def cached_run(lab: str, params: str | None = None, seed: int = 0, **overrides):
    """One run per distinct set-up, shared between tests (results are read-only by convention)."""
    return reglab.run(lab, params=params, seed=seed, overrides=overrides or None)


@pytest.fixture(scope="session")
def run_lab():
    return cached_run


def cli(capsys, *argv):
    """``reglab ARGV...`` in this process: ``(exit status, stdout, stderr)`` (argparse's own exits included)."""
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err
