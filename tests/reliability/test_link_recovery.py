"""A running ``companion ugv`` whose vehicle link drops and comes back: it reopens and resumes.

Real processes as in test_daemon_restart.py: ``sitl radio``, one ``sitl vehicle --model rover``,
``companion ugv`` for UGV 2 and the test's signed leader. Three ways the link drops:

* **serial**: the daemon's vehicle link is a serial device at a fixed path (a pty behind a
  symlink, as udev's /dev/serial/by-id names); :class:`PtyRelay` stands in for the autopilot's
  USB port and relays its bytes to the simulated vehicle. The port vanishes for 7 s (a USB
  autopilot rebooting) and comes back at the same path;
* **udpout** (the fleet's configs): the ``sitl vehicle`` process is stopped and started again
  on the same port 3 s later;
* **udpin**: the daemon listens and the vehicle sends to it; the vehicle restarted comes from a
  new source port, which the daemon must pin after its old autopilot was silent.

Checks: the daemon stays up and its watchdog pinged throughout, the truck is held (no position
broadcast while its autopilot is unheard), commands reach the vehicle again within 5 s of the
port's return (:data:`RESUME_S`), each loss and return is one JSON event, ``STATUS=`` shows the
link's state, the daemon's stdout holds JSON lines only, and it exits 0 on SIGTERM.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import select
import signal
import socket
import threading
import time
import tty
from pathlib import Path
from typing import Any

import pytest
import yaml
from reliability_rt import exit_statuses, following, positions_between, ugv_fleet, wait_until

from companion.link.dialect import hybridswarm as mavlink
from sitl.realtime import LOOPBACK, ManagedProcess, free_udp_ports

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(120)]

pytest.importorskip("serial")

SYSID = 2
#: how long the serial port is gone: the issue's USB autopilot rebooting
UNPLUGGED_S = 7.0
#: how long the vehicle process is down in the UDP cases (longer than the vehicle timeout)
DOWN_S = 3.0
#: commands must reach the vehicle again within this of the port's return
RESUME_S = 5.0
#: the companion's system id on the vehicle link (GCS)
GCS_SYSID = 255
#: channels the truck drives (steering, throttle); 65535 in RC_CHANNELS: no live override
DRIVE_CHANNELS = (1, 3)
NO_OVERRIDE = 65535


class PtyRelay:
    """The autopilot's serial port: a pty at ``path`` (a symlink to its slave) whose bytes go to
    and come from a ``sitl vehicle`` at ``vehicle`` over UDP. :meth:`unplug` makes the device
    vanish (the daemon's reads and writes fail, the path is gone), :meth:`plug` brings a new one
    to the same path. The daemon's RC_CHANNELS_OVERRIDE frames are timed as they arrive."""

    def __init__(self, path: Path, vehicle: tuple[str, int]) -> None:
        self.path = path
        self.vehicle = vehicle
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOPBACK, 0))
        self.sock.setblocking(False)
        self.master: int | None = None
        self.slave: int | None = None
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        #: monotonic times of the daemon's RC overrides
        self.commands: list[float] = []
        self._want = True
        self._applied = threading.Event()
        self._stop = threading.Event()
        self._plug()
        self.thread = threading.Thread(target=self._run, daemon=True, name="pty-relay")
        self.thread.start()

    def _plug(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        os.symlink(os.ttyname(self.slave), self.path)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True

    def _unplug(self) -> None:
        os.remove(self.path)
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None

    def _change(self, plugged: bool) -> float:
        self._applied.clear()
        self._want = plugged
        assert self._applied.wait(2.0)
        return time.monotonic()

    def plug(self) -> float:
        """Bring the port back; returns when (monotonic)."""
        return self._change(True)

    def unplug(self) -> float:
        """Make the port vanish; returns when (monotonic)."""
        return self._change(False)

    def first_command_after(self, t: float) -> float | None:
        return next((c for c in list(self.commands) if c >= t), None)

    def _run(self) -> None:
        while not self._stop.is_set():
            if self._want != (self.master is not None):
                self._plug() if self._want else self._unplug()
            self._applied.set()
            fds = [self.sock] + ([self.master] if self.master is not None else [])
            for fd in select.select(fds, [], [], 0.02)[0]:
                if fd is self.sock:
                    self._from_vehicle()
                else:
                    self._from_daemon()

    def _from_vehicle(self) -> None:
        try:
            data = self.sock.recv(4096)
        except OSError:
            return
        if self.master is not None:
            with contextlib.suppress(OSError):
                os.write(self.master, data)

    def _from_daemon(self) -> None:
        assert self.master is not None
        try:
            data = os.read(self.master, 4096)
        except OSError:
            return
        with contextlib.suppress(OSError):
            self.sock.sendto(data, self.vehicle)
        now = time.monotonic()
        for msg in self.parser.parse_buffer(data) or []:
            if msg.get_type() == "RC_CHANNELS_OVERRIDE" and msg.get_srcSystem() == GCS_SYSID:
                self.commands.append(now)

    def close(self) -> None:
        self._stop.set()
        self.thread.join(2.0)
        if self.master is not None:
            self._unplug()
        self.sock.close()


class OverrideWatch:
    """A second client of a ``sitl vehicle`` (its ``udpin`` port answers every client): the
    times its RC_CHANNELS showed a live override on the drive channels, i.e. the daemon's
    commands reached the vehicle."""

    def __init__(self, port: int) -> None:
        from pymavlink import mavutil

        self.conn = mavutil.mavlink_connection(f"udpout:{LOOPBACK}:{port}", source_system=253,
                                               source_component=190)
        self.seen: list[float] = []
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True, name="override-watch")
        self.thread.start()

    def _run(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            if time.monotonic() >= next_hb:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0)
                next_hb = time.monotonic() + 0.3
            msg = self.conn.recv_match(type="RC_CHANNELS", blocking=True, timeout=0.05)
            if msg is not None and msg.get_srcSystem() == SYSID and any(
                    getattr(msg, f"chan{ch}_raw") != NO_OVERRIDE for ch in DRIVE_CHANNELS):
                self.seen.append(time.monotonic())

    def first_after(self, t: float) -> float | None:
        return next((s for s in list(self.seen) if s >= t), None)

    def close(self) -> None:
        self._stop.set()
        self.thread.join(2.0)
        self.conn.close()


def _set_connection(config: Path, connection: str) -> None:
    data = yaml.safe_load(config.read_text(encoding="utf-8"))
    data["links"]["vehicle"]["connection"] = connection
    config.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def _with_mavlink(argv: list[str], url: str) -> list[str]:
    """A ``sitl vehicle`` command line with its ``--mavlink`` replaced."""
    k = argv.index("--mavlink")
    return [*argv[:k + 1], url, *argv[k + 2:]]


def _start_vehicle(fleet: Any, name: str, argv: list[str]) -> tuple[ManagedProcess, float]:
    """Start a ``sitl vehicle``; returns it and when its port was open (monotonic)."""
    proc = ManagedProcess(name, argv, fleet.workdir)
    fleet.processes.append(proc)
    assert proc.wait_for_output(lambda s: "sitl vehicle:" in s, 20.0), proc.stderr()[-2000:]
    return proc, time.monotonic()


def _json_only(stdout: str) -> list[dict[str, Any]]:
    """Every line of a daemon's stdout as JSON (a stray library print fails here)."""
    events = []
    for line in stdout.splitlines():
        if line.strip():
            events.append(json.loads(line))
    return events


def _named(events: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    return [e for e in events if e.get("event") == name]


#: the units' WatchdogSec: systemd kills a daemon whose pings are further apart
WATCHDOG_S = 5.0


def _longest_ping_gap(member: Any, t0: float, t1: float) -> float:
    """The longest time (monitor s) between the daemon's WATCHDOG=1 pings over ``[t0, t1]``,
    counting from ``t0`` and up to ``t1``."""
    times = [t0] + [t for t, _ in member.notify.lines("WATCHDOG=1") if t0 < t < t1] + [t1]
    return max(b - a for a, b in zip(times, times[1:], strict=False))


def test_a_serial_port_gone_for_7_s_is_reopened_and_commands_resume(tmp_path: Path) -> None:
    with ugv_fleet(tmp_path / "run", (SYSID,)) as fleet:
        member = fleet.member(SYSID)
        port = tmp_path / "ttyACM-autopilot"
        _set_connection(member.config, str(port))
        relay = PtyRelay(port, (LOOPBACK, member.vehicle_port))
        try:
            with following(fleet) as leader:
                assert wait_until(lambda: relay.first_command_after(0.0) is not None
                                  and positions_between(fleet, SYSID, 0.0,
                                                        fleet.monitor.now()).size, 15.0, leader)
                leader.run(3.0)
                unplugged = relay.unplug()
                unplugged_at = fleet.monitor.now()
                leader.run(UNPLUGGED_S / 2)
                during = fleet.probe(member, timeout=3.0)
                leader.run(max(0.0, unplugged + UNPLUGGED_S - time.monotonic()))
                assert member.daemon is not None and member.daemon.alive()
                back = relay.plug()
                back_at = fleet.monitor.now()
                assert wait_until(lambda: relay.first_command_after(back) is not None,
                                  RESUME_S + 1.0, leader), member.daemon.stdout()[-3000:]
                first = relay.first_command_after(back)
                assert first is not None
                resumed_s = first - back
                assert wait_until(lambda: positions_between(fleet, SYSID, back_at,
                                                            fleet.monitor.now()).size,
                                  RESUME_S, leader)
                leader.run(2.0)
                held = positions_between(fleet, SYSID, unplugged_at + 1.5, back_at)
                pings = _longest_ping_gap(member, unplugged_at, back_at)
                statuses = [line for _, line in member.notify.lines("STATUS=")]
            stdout = member.daemon.stdout()
        finally:
            relay.close()
        print(f"serial: commands resumed {resumed_s:.2f} s after the port came back; "
              f"watchdog pings at most {pings:.1f} s apart while it was gone; vehicle at "
              f"{during.ground_speed_mps} m/s meanwhile")
        assert resumed_s <= RESUME_S
        assert exit_statuses(fleet) == {SYSID: 0}
        events = _json_only(stdout)
        (lost,) = _named(events, "vehicle_link_lost")
        (reopened,) = _named(events, "vehicle_link_reopened")
        assert "read failed" in lost["error"] or "write failed" in lost["error"], lost
        assert reopened["attempts"] >= 2 and UNPLUGGED_S <= reopened["downtime_s"] <= 10.0
        assert "No such file" in reopened["last_error"]
        assert _named(events, "autopilot_lost") and _named(events, "autopilot_up")
        assert not [e for e in events if e.get("event") == "step_error"]
        assert any(re.search(r"vehicle link down \d+\.\d s \(reopening, attempt \d+\)", s)
                   for s in statuses), statuses
        assert "vehicle link" not in statuses[-1]
        assert pings < WATCHDOG_S, "the loop must go on while the port is gone"
        assert held.size == 0, "the truck broadcast a position while its autopilot was unheard"
        assert during.ground_speed_mps is not None and during.ground_speed_mps < 0.3


def test_udpout_rides_out_the_vehicle_process_restarting(tmp_path: Path) -> None:
    with ugv_fleet(tmp_path / "run", (SYSID,)) as fleet, following(fleet) as leader:
        member = fleet.member(SYSID)
        assert member.vehicle is not None and member.daemon is not None
        watch = OverrideWatch(member.vehicle_port)
        try:
            assert wait_until(lambda: watch.first_after(0.0) is not None, 15.0, leader)
            leader.run(2.0)
            argv = member.vehicle.argv
            member.vehicle.stop()
            stopped = time.monotonic()
            stopped_at = fleet.monitor.now()
            leader.run(DOWN_S)
            assert member.daemon.alive()
            vehicle, back = _start_vehicle(fleet, f"vehicle-{SYSID}-restart", argv)
            back_at = fleet.monitor.now()
            assert wait_until(lambda: watch.first_after(back) is not None, RESUME_S + 1.0,
                              leader), member.daemon.stdout()[-3000:]
            first = watch.first_after(back)
            assert first is not None
            resumed_s = first - back
            leader.run(2.0)
            # positions from the silence only: the new vehicle may answer before back_at is read
            held = positions_between(fleet, SYSID, stopped_at + 1.5, back_at - 0.5)
            pings = _longest_ping_gap(member, stopped_at, back_at)
        finally:
            watch.close()
    print(f"udpout: vehicle down {back - stopped:.1f} s; commands at the vehicle again "
          f"{resumed_s:.2f} s after its port was open")
    assert resumed_s <= RESUME_S
    assert exit_statuses(fleet) == {SYSID: 0}
    events = _json_only(member.daemon.stdout())
    assert _named(events, "vehicle_link_lost") == []      # the socket never failed
    assert len(_named(events, "autopilot_lost")) == 1 and len(_named(events, "autopilot_up")) == 2
    assert pings < WATCHDOG_S and held.size == 0


def test_udpin_pins_the_vehicle_restarted_from_a_new_address(tmp_path: Path) -> None:
    (listen_port,) = free_udp_ports(1)
    with ugv_fleet(tmp_path / "run", (SYSID,)) as fleet:
        member = fleet.member(SYSID)
        _set_connection(member.config, f"udpin:{LOOPBACK}:{listen_port}")
        with following(fleet) as leader:
            assert member.vehicle is not None and member.daemon is not None
            argv = _with_mavlink(member.vehicle.argv, f"udpout:{LOOPBACK}:{listen_port}")
            member.vehicle.stop()
            first, _ = _start_vehicle(fleet, f"vehicle-{SYSID}-a", argv)

            def pins() -> list[dict[str, Any]]:
                return _named(member.daemon.json_events(), "vehicle_link_pinned")

            assert wait_until(lambda: len(pins()) == 1, 15.0, leader)
            leader.run(3.0)
            first.stop()
            stopped_at = fleet.monitor.now()
            leader.run(DOWN_S)
            second, back = _start_vehicle(fleet, f"vehicle-{SYSID}-b", argv)
            back_wall = time.time() - (time.monotonic() - back)
            back_at = fleet.monitor.now()
            assert wait_until(lambda: len(pins()) == 2, RESUME_S + 1.0, leader), \
                member.daemon.stdout()[-3000:]
            resumed_s = pins()[1]["ts"] - back_wall
            pinned = time.monotonic() - (time.time() - pins()[1]["ts"])
            assert wait_until(lambda: positions_between(fleet, SYSID, back_at,
                                                        fleet.monitor.now()).size,
                              RESUME_S, leader)
            leader.run(3.0)
            second.signal(signal.SIGINT)
            assert second.wait(10.0) == 0
            ran_s = time.monotonic() - pinned
            # positions from the silence only: the new vehicle may answer before back_at is read
            held = positions_between(fleet, SYSID, stopped_at + 1.5, back_at - 0.5)
    accepted = int(re.search(r"'rc_accepted': (\d+)", second.stdout()).group(1))
    print(f"udpin: the restarted vehicle pinned {resumed_s:.2f} s after its port was open; "
          f"it accepted {accepted} RC overrides in the {ran_s:.1f} s after")
    assert resumed_s <= RESUME_S
    assert accepted >= 0.5 * 20.0 * ran_s, "commands did not flow to the new address"
    assert exit_statuses(fleet) == {SYSID: 0}
    events = _json_only(member.daemon.stdout())
    first_pin, second_pin = _named(events, "vehicle_link_pinned")
    # the first unpin is the restart's; a second may follow once the test stopped the vehicle
    unpinned = _named(events, "vehicle_link_unpinned")[0]
    assert unpinned["ts"] < second_pin["ts"]
    assert unpinned["autopilot"] == first_pin["autopilot"] == second_pin["previous"]
    assert second_pin["autopilot"] != first_pin["autopilot"]
    # silent_s is logged to 0.01 s; the unpin is due once the silence passes the timeout
    assert unpinned["silent_s"] >= fleet.member(SYSID).cfg.links.vehicle.timeout_s
    assert _named(events, "vehicle_link_lost") == [] and held.size == 0
