"""Live view: ``reglab run --connect`` / ``--view`` stream the run to a rerun viewer while it is simulated.

Headless, the viewer is ``rerun --serve-grpc --save FILE``: a viewer server that writes what it receives,
so the test can count what arrived.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from reglab.cli.commands import main
from reglab.errors import ReglabError
from reglab.recording.live import viewer_address, wait_for_viewer

RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rows(path: Path, entity: str) -> int:
    """Samples (not the static styling) of one entity."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a file a server saved has no footer; rows are all there
        return sum(c.num_rows for c in RrdReader(str(path)).stream() if c.entity_path == entity and not c.is_static)


class ViewerServer:
    """``rerun --serve-grpc`` on a free port, saving what it receives.

    The ``rerun`` on PATH is a Python launcher that runs the viewer binary as its child: the server gets a
    session of its own, and stopping it signals the whole group (terminating the launcher alone left the
    binary running, one per test run).
    """

    def __init__(self, folder: Path, port: int | None = None):
        self.port = port or free_port()
        self.saved = folder / "received.rrd"
        self.process = subprocess.Popen(
            [RERUN, "--serve-grpc", "--port", str(self.port), "--save", str(self.saved)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            wait_for_viewer(f"rerun+http://127.0.0.1:{self.port}/proxy", timeout=20.0)
        except BaseException:
            self.stop()
            raise

    def stop(self) -> Path:
        try:
            os.killpg(self.process.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass  # already gone
        self.process.wait(timeout=20)
        return self.saved


@pytest.mark.parametrize(
    ("text", "url"),
    [
        ("9876", "rerun+http://127.0.0.1:9876/proxy"),
        ("lab-pc:9000", "rerun+http://lab-pc:9000/proxy"),
        ("rerun+http://10.0.0.2:9876/proxy", "rerun+http://10.0.0.2:9876/proxy"),
    ],
)
def test_a_viewer_address_is_a_port_host_port_or_url(text, url):
    assert viewer_address(text) == url


@pytest.mark.parametrize(
    "text", ["http://x:1/proxy", "rerun+http://x:1/", "70000", "localhost", "rerun://h:99999/proxy"]
)
def test_a_bad_viewer_address_says_what_is_accepted(text):
    with pytest.raises(ReglabError, match="connect"):
        viewer_address(text)


def test_connect_streams_every_sample_to_a_running_viewer_and_still_writes_the_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    server = ViewerServer(tmp_path)
    try:
        status = main(["run", "pendulum", "--connect", str(server.port), "--out", "kept.rrd"])
    finally:
        received = server.stop()
    assert status == 0, capsys.readouterr().err
    # 14 s at the controller's 100 Hz: 1401 samples, in the file and at the viewer alike.
    assert rows(tmp_path / "kept.rrd", "/signals/state/theta") == 1401
    assert rows(received, "/signals/state/theta") == 1401
    assert rows(received, "/signals/input/torque") == 1401


def test_connect_to_nothing_fails_before_simulating_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    status = main(["run", "pendulum", "--connect", str(free_port())])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and "no rerun viewer listens" in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_view_starts_a_viewer_and_streams_to_it(tmp_path, monkeypatch, capsys):
    """--view spawns rerun's viewer; headless, the spawn is replaced by the viewer server on the same port."""
    import rerun

    started: list[ViewerServer] = []

    def spawn(*, port, connect, **_):
        assert connect is False  # reglab adds the viewer as a sink beside the file itself
        started.append(ViewerServer(tmp_path, port))

    monkeypatch.setattr(rerun, "spawn", spawn)
    monkeypatch.setattr("reglab.recording.live.DEFAULT_PORT", free_port())
    import reglab.recording.live

    monkeypatch.setattr(reglab.recording.live.spawn_viewer, "__defaults__", (reglab.recording.live.DEFAULT_PORT,))
    monkeypatch.chdir(tmp_path)
    try:
        status = main(["run", "pendulum", "--view", "--no-record"])
    finally:
        received = started[0].stop() if started else None
    assert status == 0, capsys.readouterr().err
    assert received is not None and rows(received, "/signals/state/theta") == 1401
