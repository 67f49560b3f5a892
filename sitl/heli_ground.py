"""Ground contact of :class:`sitl.heli.Helicopter`: resting on the skids and the touchdown rule.

Resting, the skid reference point stays at z = 0 (no sinking), the attitude stays level, and
horizontal forces are held by Coulomb friction ``ground_friction * N``; the heli lifts off when
the vertical rotor force exceeds its weight. A touchdown faster than
``crash_vertical_speed_mps`` downward, tilted more than ``crash_tilt_deg``, or (with
``tipover_lateral_speed_mps`` > 0) moving across its skids faster than that, is a crash: a skid
that catches while the heli slides sideways rolls it over about that skid (dynamic rollover,
FAA *Helicopter Flying Handbook*, FAA-H-8083-21B, ch. 11), so a skid undercarriage lands with
little sideways speed while it may slide along the skids. A crash sets ``crashed`` (reason in
``crash_reason``), stops the rotor and freezes the vehicle; a gentle touchdown levels it on its
skids. A mixin: it works on the helicopter's own state.
"""

from __future__ import annotations

import math


class SkidContact:
    """The ground phases of the helicopter's state (:mod:`sitl.heli` owns the attributes)."""

    def _ground(self, h: float, accn: float, acce: float, accd: float) -> None:
        """Resting on the skids: no sinking, level, Coulomb friction on the ground plane."""
        if accd < 0.0:
            self.on_ground = False
            self._an, self._ae, self._ad = accn, acce, accd
            self._vd = accd * h
            self._vn += accn * h
            self._ve += acce * h
            self._n += self._vn * h
            self._e += self._ve * h
            self._d += self._vd * h
            return
        self._p = self._q = self._r = 0.0
        self._vd = 0.0
        self._ad = 0.0
        fric = self.params.ground_friction * accd
        vn, ve = self._vn, self._ve
        vh = math.sqrt(vn * vn + ve * ve)
        fh = math.sqrt(accn * accn + acce * acce)
        if vh < 1e-6:
            if fh <= fric:
                self._vn = self._ve = 0.0
                self._an = self._ae = 0.0
                return
            an = accn - fric * accn / fh
            ae = acce - fric * acce / fh
        else:
            an = accn - fric * vn / vh
            ae = acce - fric * ve / vh
        nvn = vn + an * h
        nve = ve + ae * h
        if vh >= 1e-6 and nvn * vn + nve * ve <= 0.0 and fh <= fric:
            nvn = nve = 0.0
        self._an = (nvn - vn) / h
        self._ae = (nve - ve) / h
        self._vn, self._ve = nvn, nve
        self._n += nvn * h
        self._e += nve * h

    def _touchdown(self, r33: float) -> None:
        p = self.params
        sink = self._vd
        q0, q1, q2, q3 = self._q0, self._q1, self._q2, self._q3
        # Speed across the skids: the ground velocity along body y.
        side = (2.0 * (q1 * q2 - q0 * q3) * self._vn + (1.0 - 2.0 * (q1 * q1 + q3 * q3))
                * self._ve + 2.0 * (q2 * q3 + q0 * q1) * self._vd)
        limit = p.tipover_lateral_speed_mps
        tipped = limit > 0.0 and abs(side) > limit
        if sink > p.crash_vertical_speed_mps or r33 < self._crash_tilt_cos or tipped:
            self.crashed = True
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, r33))))
            kinds = []
            if sink > p.crash_vertical_speed_mps:
                kinds.append("hard")
            if r33 < self._crash_tilt_cos:
                kinds.append("tilted")
            if tipped:
                kinds.append("sideways")
            self.crash_reason = (f"{' and '.join(kinds)} touchdown at t={self._time:.2f} s: "
                                 f"{sink:.2f} m/s down, {side:.2f} m/s sideways, "
                                 f"tilt {tilt:.1f} deg")
            self._vn = self._ve = self._vd = 0.0
            self._an = self._ae = self._ad = 0.0
            self._p = self._q = self._r = 0.0
            self._omega = self._omega_ref = 0.0
            self._d = -r33 * p.skid_height_m
            self.on_ground = True
            return
        yaw = math.atan2(2.0 * (self._q0 * self._q3 + self._q1 * self._q2),
                         1.0 - 2.0 * (self._q2 * self._q2 + self._q3 * self._q3))
        self._q0, self._q1, self._q2, self._q3 = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
        self._p = self._q = self._r = 0.0
        self._vd = 0.0
        self._ad = 0.0
        self._d = -p.skid_height_m
        self.on_ground = True
