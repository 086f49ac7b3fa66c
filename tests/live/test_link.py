"""The link's write timeout: a port that takes no byte for WRITE_TIMEOUT_S is an error, a slow write that succeeds
is not (pyserial's own write raised then: pyserial issue #281, a flaky live test under load)."""
from __future__ import annotations

import os
import time
import tty

import pytest

import transfer.live.link as link_mod
from transfer.live.link import LinkError, RobotLink

pytestmark = pytest.mark.skipif(os.name != "posix", reason="a pty")


@pytest.fixture
def pty_link():
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    link = RobotLink(os.ttyname(slave), 115200)
    yield link, master
    link.serial.close()
    for fd in (master, slave):
        os.close(fd)


def _read_all(master: int) -> bytes:
    out = b""
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        try:
            out += os.read(master, 65536)
        except BlockingIOError:
            time.sleep(0.01)
    return out


def test_a_write_that_succeeds_slowly_is_not_a_timeout(pty_link, monkeypatch):
    """The write's own syscall returns after the timeout (a thread that waited that long for the GIL or the CPU):
    every byte was taken, so the command is sent and logged, and the peer reads it.  (pyserial's own write, which
    the link was built on with the same timeout, raises here: its deadline has passed when the write returns.)"""
    link, master = pty_link
    real_write = os.write

    def slow_write(fd, data):
        n = real_write(fd, data)
        time.sleep(link_mod.WRITE_TIMEOUT_S + 0.2)  # the timeout passes after the bytes went
        return n

    monkeypatch.setattr(os, "write", slow_write)
    link.send(b"\x91\x00\x64\x00\x64")
    monkeypatch.setattr(os, "write", real_write)
    assert [c for _, c in link.sent] == [b"\x91\x00\x64\x00\x64"]
    assert _read_all(master) == b"\x91\x00\x64\x00\x64"


def test_a_port_nobody_reads_times_out_with_the_port_named(pty_link, monkeypatch):
    """Nobody reads the master: the pty's buffer fills, no byte is taken for the timeout, and the error says so."""
    link, _ = pty_link
    monkeypatch.setattr(link_mod, "WRITE_TIMEOUT_S", 0.2)
    t0 = time.monotonic()
    with pytest.raises(LinkError, match=rf"port {link.port}: write timed out.*0.2 s"):
        link.send(b"\x80" * (4 << 20))  # 4 MB: more than any pty buffer holds
    assert time.monotonic() - t0 < 5.0
    assert link.sent == []  # not logged as sent
