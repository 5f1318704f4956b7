"""A pseudo-terminal pair: the emulator owns the master side, the driver opens `path` (the
slave device, e.g. /dev/pts/7) as it would a USB serial adapter."""

from __future__ import annotations

import contextlib
import os
import select
import tty


class PtyPort:
    """Raw (no echo, no line editing) pty; writes never block (bytes nobody reads are dropped,
    as on a serial line with nothing listening)."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self._slave)
        self.dropped = 0

    def read(self, timeout_s: float) -> bytes:
        """Whatever arrived within `timeout_s` (b"" when nothing did)."""
        ready, _, _ = select.select([self.master], [], [], timeout_s)
        if not ready:
            return b""
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self.master, view)
            except BlockingIOError:
                self.dropped += len(view)
                return
            except OSError:
                return
            view = view[n:]

    def close(self) -> None:
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
