"""Shared fixtures: the project's folders and palette, found from this file (tests are project code)."""

from __future__ import annotations

import shutil
import signal
import socket
import struct
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import settings

from abte_dsl import compiled
from abte_dsl.bt.palettes import read_palette

ROOT = Path(__file__).resolve().parent.parent

settings.register_profile("suite", deadline=None, derandomize=True, database=None)
settings.load_profile("suite")

# Programs a test may need beyond Python, with the package that brings each (CI installs them all).
PROGRAMS = {"dot": "graphviz", "chromium": "chromium"}


def pytest_configure(config):
    # A stale build makes abte_dsl run the plain modules (compiled.py), which would pass every test while
    # the build they ship, which test_compiled.py holds to the plain results, went unmeasured: refuse.
    if edited := compiled.stale():
        raise pytest.UsageError(f"{edited[0]} was edited after it was compiled, so the tests would run the "
                                "plain modules, not the build (rebuild: pip install -e .)")
    config.addinivalue_line("markers", "requires(program): skip unless the program is on PATH (e.g. 'dot')")
    # A suite started in the background (`cmd &`) has SIGINT ignored, and the commands the tests start would
    # inherit that and never see the Ctrl-C they are tested with: give them SIGINT as a terminal does.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_runtest_setup(item):
    for mark in item.iter_markers("requires"):
        program = mark.args[0]
        if shutil.which(program) is None:
            pytest.skip(f"needs `{program}`, which is not installed (apt-get install {PROGRAMS[program]})")


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def palette():
    return read_palette(ROOT / "trees" / "nodes.xml")


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A temporary folder laid out like the project root (links to its data folders), made the current
    one: paths in the docs' examples mean what they mean at the root, and what they write lands here."""
    for name in ("examples", "grammars", "scenarios", "tests", "trees"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def pytest_addoption(parser):
    parser.addoption("--long", action="store_true", default=False,
                     help="Run the long forms of the randomised tests (thousands of fuzz cases).")


def free_ports(count: int) -> int:
    """A port ``p`` with ``p`` … ``p + count - 1`` free on every interface, as the publisher binds."""
    for _ in range(50):
        probe = socket.socket()
        probe.bind(("", 0))
        first = probe.getsockname()[1]
        held = [probe]
        try:
            for port in range(first + 1, first + count):
                s = socket.socket()
                held.append(s)
                s.bind(("", port))
            return first
        except OSError:
            continue
        finally:
            for s in held:
                s.close()
    pytest.skip("no run of free ports")


@contextmanager
def groot2_client(port: int):
    """``ask(kind, body=None)``: a Groot2 request to the publisher on ``port``, its reply's parts; and a
    socket subscribed to the publisher's notices (``port + 1``). Closed after the block; never hangs."""
    zmq = pytest.importorskip("zmq")
    context = zmq.Context()
    sock, notices = context.socket(zmq.REQ), context.socket(zmq.SUB)
    for s in (sock, notices):
        s.setsockopt(zmq.RCVTIMEO, 5000)
        s.setsockopt(zmq.LINGER, 0)
    sock.connect(f"tcp://127.0.0.1:{port}")
    notices.connect(f"tcp://127.0.0.1:{port + 1}")
    notices.setsockopt(zmq.SUBSCRIBE, b"")

    def ask(kind: str, body: bytes | None = None) -> list[bytes]:
        sock.send_multipart([struct.pack("<BBI", 2, ord(kind), 7)] + ([body] if body is not None else []))
        return sock.recv_multipart()

    try:
        yield ask, notices
    finally:
        sock.close()
        notices.close()
        context.term()
