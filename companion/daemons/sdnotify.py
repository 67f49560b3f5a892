"""systemd's notify protocol (sd_notify(3)) without libsystemd.

The protocol is one datagram per notification, newline-separated ``KEY=VALUE`` lines, sent to the
AF_UNIX socket named by ``$NOTIFY_SOCKET`` (a leading ``@`` means the Linux abstract namespace).
With ``Type=notify`` systemd waits for ``READY=1``; with ``WatchdogSec=`` it sets
``$WATCHDOG_USEC`` (and ``$WATCHDOG_PID``) and expects ``WATCHDOG=1`` more often than that
(we ping at half the interval); ``STOPPING=1`` announces the shutdown, ``STATUS=`` is shown by
``systemctl status``, ``EXTEND_TIMEOUT_USEC=`` buys time during a long stop (a UAV landing).
Without ``$NOTIFY_SOCKET`` (started by hand, in tests) every call is a no-op.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Mapping


class SdNotifier:
    """Sender of notifications to the service manager named in ``env`` (default the process's)."""

    def __init__(self, env: Mapping[str, str] | None = None) -> None:
        env = os.environ if env is None else env
        raw = env.get("NOTIFY_SOCKET", "")
        self.address: str | None = None
        if raw:
            self.address = "\0" + raw[1:] if raw.startswith("@") else raw
        self.watchdog_usec = _watchdog_usec(env)
        self.sent = 0
        self.errors = 0
        self._sock: socket.socket | None = None

    @property
    def enabled(self) -> bool:
        return self.address is not None

    @property
    def watchdog_interval(self) -> float | None:
        """Seconds between WATCHDOG=1 pings (half of WATCHDOG_USEC), ``None`` without a watchdog."""
        if self.watchdog_usec is None:
            return None
        return self.watchdog_usec / 2e6

    def notify(self, *lines: str, **fields: object) -> bool:
        """Send ``lines`` (``"KEY=VALUE"``) and ``fields`` (``KEY=value``) as one datagram.

        Returns whether a datagram went out; failures are counted in ``errors``, never raised.
        """
        if self.address is None:
            return False
        parts = list(lines) + [f"{k}={_one_line(v)}" for k, v in fields.items()]
        payload = ("\n".join(parts) + "\n").encode("utf-8")
        try:
            if self._sock is None:
                self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
                self._sock.setblocking(False)
            self._sock.sendto(payload, self.address)
        except OSError:
            self.errors += 1
            return False
        self.sent += 1
        return True

    def ready(self, status: str | None = None) -> bool:
        return self._with_status("READY=1", status)

    def watchdog(self) -> bool:
        return self.notify("WATCHDOG=1")

    def stopping(self, status: str | None = None) -> bool:
        return self._with_status("STOPPING=1", status)

    def status(self, text: str) -> bool:
        return self.notify(STATUS=text)

    def extend_timeout(self, seconds: float) -> bool:
        """Ask for ``seconds`` more of the current start/stop timeout (EXTEND_TIMEOUT_USEC)."""
        return self.notify(EXTEND_TIMEOUT_USEC=int(seconds * 1e6))

    def _with_status(self, line: str, status: str | None) -> bool:
        if status is None:
            return self.notify(line)
        return self.notify(line, STATUS=status)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


def _one_line(value: object) -> str:
    return str(value).replace("\n", " ")


def _watchdog_usec(env: Mapping[str, str]) -> int | None:
    raw = env.get("WATCHDOG_USEC")
    if not raw:
        return None
    pid = env.get("WATCHDOG_PID")
    if pid and pid.strip() != str(os.getpid()):
        return None
    try:
        usec = int(raw)
    except ValueError:
        return None
    return usec if usec > 0 else None


def notify(*lines: str, **fields: object) -> bool:
    """One-shot :meth:`SdNotifier.notify` with the process environment."""
    notifier = SdNotifier()
    try:
        return notifier.notify(*lines, **fields)
    finally:
        notifier.close()
