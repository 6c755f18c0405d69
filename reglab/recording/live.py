"""Watching a run live: the address of a rerun viewer, checked before anything is simulated.

``reglab run ... --view`` starts a native rerun viewer and streams the run to it as it is simulated;
``--connect ADDR`` streams to a viewer (or a ``rerun --serve-grpc`` / ``rerun --serve-web`` server) that is
already running.  The run still writes its ``.rrd`` file unless ``--no-record`` says not to: a live view is
for watching, the file is what is kept.  The address is checked first, so a typo costs no simulation.
"""

from __future__ import annotations

import socket
import time
import urllib.parse

from reglab.errors import ReglabError

__all__ = ["DEFAULT_PORT", "spawn_viewer", "viewer_address", "wait_for_viewer"]

#: rerun's own default gRPC port.
DEFAULT_PORT = 9876
_SCHEMES = ("rerun", "rerun+http", "rerun+https")


def viewer_address(text: str) -> str:
    """The gRPC URL of a viewer given as a port (``9876``), ``HOST:PORT`` or a ``rerun+http://HOST:PORT/proxy`` URL."""
    text = str(text).strip()
    if text.isdigit():
        return _url("127.0.0.1", _port(text, text))
    if "://" not in text:
        host, sep, port = text.rpartition(":")
        if sep and host and port.isdigit():
            return _url(host, _port(port, text))
        raise ReglabError(
            f"--connect {text!r} is not a viewer address; give a port (9876), HOST:PORT, or a URL such as "
            f"rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy"
        )
    parsed = urllib.parse.urlparse(text)
    if parsed.scheme not in _SCHEMES or parsed.path != "/proxy" or not parsed.hostname:
        raise ReglabError(
            f"--connect {text!r}: a viewer URL's scheme is {', '.join(s + '://' for s in _SCHEMES)} and its path "
            f"/proxy, e.g. rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy"
        )
    try:
        parsed.port  # noqa: B018 -- urlparse checks the port only when asked
    except ValueError:
        raise ReglabError(f"--connect {text!r}: the port must be a number in 1..65535") from None
    return text


def _port(text: str, what: str) -> int:
    port = int(text)
    if not 1 <= port <= 65535:
        raise ReglabError(f"--connect {what!r}: the port must be a number in 1..65535")
    return port


def _url(host: str, port: int) -> str:
    return f"rerun+http://{host}:{port}/proxy"


def wait_for_viewer(url: str, timeout: float = 2.0) -> None:
    """Raise a ReglabError unless something listens at the viewer ``url`` within ``timeout`` seconds."""
    parsed = urllib.parse.urlparse(url)
    host = parsed.hostname or "127.0.0.1"
    port = parsed.port or (443 if parsed.scheme == "rerun+https" else DEFAULT_PORT)
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, port), timeout=timeout):
                return
        except OSError as exc:
            reason = exc.strerror or type(exc).__name__
            if time.monotonic() >= deadline:
                break
            time.sleep(0.1)  # a viewer that is starting up opens its port in a moment
    raise ReglabError(
        f"no rerun viewer listens at {url} ({reason}); start one (rerun, or headless: rerun --serve-web) "
        "or use --view to have reglab start it"
    )


def spawn_viewer(port: int = DEFAULT_PORT) -> str:
    """Start a native rerun viewer listening on ``port`` (or find one already there); return its URL."""
    import rerun as rr

    url = _url("127.0.0.1", port)
    try:
        wait_for_viewer(url, timeout=0.2)
        return url  # a viewer is already there: rerun would only reuse it
    except ReglabError:
        pass
    try:
        rr.spawn(port=port, connect=False, hide_welcome_screen=True)
    except Exception as exc:  # the viewer binary is missing or does not start
        raise ReglabError(f"could not start a rerun viewer: {exc}") from None
    try:
        wait_for_viewer(url, timeout=10.0)
    except ReglabError:
        raise ReglabError(
            "the rerun viewer did not start (no display?); on a headless machine run `rerun --serve-web` "
            "yourself and pass --connect, or open the recording afterwards"
        ) from None
    return url
