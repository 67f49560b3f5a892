"""``companion status CONNECTION [--timeout S]``: a vehicle's health, position, armed state, mode.

A MAVSDK client (the native ``mavsdk`` 4.x binding) connects as a ground station (system id
:data:`GCS_SYSID`), waits for the first autopilot on ``CONNECTION`` and for its telemetry, and
prints one ``key: value`` line per item. Exit 0 when everything arrived, 1 on timeout (saying
what is missing), 2 for a connection string MAVSDK refuses.

``CONNECTION`` is a pymavlink string as everywhere else in the project (``udpin:0.0.0.0:14550``,
``udpout:HOST:PORT``, ``tcp:HOST:PORT``, ``/dev/ttyAMA0,921600``) or a MAVSDK URL
(``udpin://0.0.0.0:14550``, ``serial:///dev/ttyACM0:57600``).
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TextIO

#: the ids this client uses (a ground station that does not clash with QGC's 255/190)
GCS_SYSID = 245
GCS_COMPID = 190
#: what must arrive for a complete status
ITEMS = ("health", "position", "armed", "flight_mode")

#: seconds to keep listening once every item arrived (health settles on the first SYS_STATUS)
SETTLE_S = 1.5

EXIT_OK = 0
EXIT_TIMEOUT = 1
EXIT_USAGE = 2


def mavsdk_url(connection: str) -> str:
    """A pymavlink connection string as a MAVSDK connection URL (URLs pass unchanged)."""
    if "://" in connection:
        return connection
    scheme, sep, rest = connection.partition(":")
    if sep and scheme in ("udpin", "udp"):
        return f"udpin://{rest}"
    if sep and scheme in ("udpout", "udpbcast"):
        return f"udpout://{rest}"
    if sep and scheme in ("tcp", "tcpout"):
        return f"tcpout://{rest}"
    if sep and scheme == "tcpin":
        return f"tcpin://{rest}"
    device, comma, baud = connection.partition(",")
    if device.startswith("/") or device.upper().startswith("COM"):
        return f"serial://{device}:{baud if comma else 57600}"
    raise ValueError(f"not a connection string: {connection!r}")


class Latest:
    """The latest value of each subscription, with a bounded wait for a set of keys."""

    def __init__(self) -> None:
        self.values: dict[str, Any] = {}
        self.cond = threading.Condition()

    def setter(self, key: str) -> Callable[[Any, Any], None]:
        def callback(value: Any, _user_data: Any = None) -> None:
            with self.cond:
                self.values[key] = value
                self.cond.notify_all()

        return callback

    def wait_for(self, keys: tuple[str, ...], deadline: float) -> bool:
        with self.cond:
            while not set(keys) <= self.values.keys():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
        return True


def _fmt(value: float, digits: int) -> str:
    return f"{value:.{digits}f}" if math.isfinite(value) else "unknown"


def format_status(sysid: int, autopilot: str, vehicle: str, values: dict[str, Any]) -> list[str]:
    """The printed lines (items not received are ``unknown``)."""
    lines = [f"system: {sysid} ({autopilot}, {vehicle})"]
    health = values.get("health")
    if health is not None:
        checks = {
            "gyro": health.is_gyrometer_calibration_ok,
            "accel": health.is_accelerometer_calibration_ok,
            "mag": health.is_magnetometer_calibration_ok,
            "local_position": health.is_local_position_ok,
            "global_position": health.is_global_position_ok,
            "home": health.is_home_position_ok,
            "armable": health.is_armable,
        }
        bad = [k for k, ok in checks.items() if not ok]
        lines.append("health: " + ("ok" if not bad else "NOT OK (" + ", ".join(bad) + ")")
                     + " [" + " ".join(f"{k}={'ok' if v else 'no'}" for k, v in checks.items())
                     + "]")
    else:
        lines.append("health: unknown")
    pos = values.get("position")
    if pos is not None:
        lines.append(f"position: lat {_fmt(pos.latitude_deg, 7)} lon {_fmt(pos.longitude_deg, 7)} "
                     f"alt {_fmt(pos.absolute_altitude_m, 2)} m "
                     f"(relative {_fmt(pos.relative_altitude_m, 2)} m)")
    else:
        lines.append("position: unknown")
    armed = values.get("armed")
    lines.append("armed: " + ("unknown" if armed is None else ("yes" if armed else "no")))
    mode = values.get("flight_mode")
    lines.append("mode: " + ("unknown" if mode is None else getattr(mode, "name", str(mode))))
    return lines


def query(connection: str, timeout: float, out: TextIO, err: TextIO) -> int:
    """Connect, wait for the items (at most ``timeout`` seconds in all), print, return status."""
    import mavsdk
    from mavsdk.plugins.telemetry import telemetry

    try:
        url = mavsdk_url(connection)
    except ValueError as exc:
        print(f"companion status: {exc}", file=err)
        return EXIT_USAGE
    mavsdk.log_subscribe(lambda level, message, file, line: True)
    deadline = time.monotonic() + timeout
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_manual(GCS_SYSID, GCS_COMPID, True))
    try:
        result = sdk.add_any_connection(url)
        if result != mavsdk.ConnectionResult.SUCCESS:
            print(f"companion status: cannot open {url}: {getattr(result, 'name', result)}",
                  file=err)
            return EXIT_USAGE
        system = sdk.first_autopilot(max(0.1, deadline - time.monotonic()))
        if system is None:
            print(f"companion status: no autopilot heard on {url} within {timeout:g} s",
                  file=err)
            return EXIT_TIMEOUT
        tel = telemetry.Telemetry(system)
        latest = Latest()
        tel.subscribe_health(latest.setter("health"))
        tel.subscribe_position(latest.setter("position"))
        tel.subscribe_armed(latest.setter("armed"))
        tel.subscribe_flight_mode(latest.setter("flight_mode"))
        complete = latest.wait_for(ITEMS, deadline)
        if complete:
            # health is first published from defaults; let SYS_STATUS refresh it
            time.sleep(max(0.0, min(SETTLE_S, deadline - time.monotonic())))
        with latest.cond:
            values = dict(latest.values)
        autopilot = getattr(system.autopilot_type(), "name", "unknown").lower()
        vehicle = getattr(system.vehicle_type(), "name", "unknown").lower()
        for line in format_status(system.get_system_id(), autopilot, vehicle, values):
            print(line, file=out)
        if not complete:
            missing = [k for k in ITEMS if k not in values]
            print(f"companion status: timed out after {timeout:g} s waiting for "
                  f"{', '.join(missing)} from system {system.get_system_id()}", file=err)
            return EXIT_TIMEOUT
        return EXIT_OK
    finally:
        sdk.destroy()
        mavsdk.log_unsubscribe()


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``companion status``."""
    parser = argparse.ArgumentParser(
        prog="companion status",
        description="Print a vehicle's health, position, armed state and flight mode (MAVSDK).",
    )
    parser.add_argument("connection", help="e.g. udpin:0.0.0.0:14550 or udpin://0.0.0.0:14550")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for the vehicle and its telemetry (default 10)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if not args.timeout > 0:
        print("companion status: --timeout must be > 0", file=sys.stderr)
        return EXIT_USAGE
    return query(args.connection, args.timeout, sys.stdout, sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
