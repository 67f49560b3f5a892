"""The helicopter's rotor and swash geometry: the hover trim and the swash plane.

:func:`hover_point` is the closed-form hover of a parameter set (blade element momentum theory,
J. G. Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed., ch. 2-3): the lift-curve slope
it implies is what :class:`sitl.heli.Helicopter` calibrates its rotor with, so the aircraft
hovers at ``hover_collective_deg``. :func:`swash_plane` turns the three servo positions back into
collective, roll and pitch (the inverse of ``companion.uav.ccpm``'s mixing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.uav import ccpm
from sitl.vehicle_params import HeliParams

__all__ = ["G", "RPM_TO_RAD_S", "HoverPoint", "ground_effect_ratio", "hover_point",
           "isa_density_ratio", "plane_matrix", "rotor_power", "swash_plane"]

#: standard gravity, m/s^2
G = 9.80665
RPM_TO_RAD_S = math.pi / 30.0
#: ISA troposphere (ICAO Doc 7488): sea-level temperature (K), lapse rate (K/m) and the density
#: exponent g M / (R L) - 1
ISA_T0_K = 288.15
ISA_LAPSE_K_PER_M = 0.0065
ISA_DENSITY_EXPONENT = 4.25588


def isa_density_ratio(altitude_m: float) -> float:
    """ISA density at ``altitude_m`` (m, troposphere) over ISA sea level:
    ``(1 - L h / T0)^(g M / (R L) - 1)``; 0.8216 at 2000 m (1.0065 of 1.225 kg/m^3)."""
    return (1.0 - ISA_LAPSE_K_PER_M * altitude_m / ISA_T0_K) ** ISA_DENSITY_EXPONENT


@dataclass(frozen=True)
class HoverPoint:
    """The hand-calculated hover point of a parameter set (:func:`hover_point`)."""

    rpm: float
    omega_rad_s: float
    tip_speed_mps: float
    thrust_n: float
    thrust_coefficient: float
    inflow_ratio: float
    induced_velocity_mps: float
    solidity: float
    lift_slope_per_rad: float
    collective_deg: float
    collective_normalized: float
    collective_pulse_us: float


def hover_point(p: HeliParams) -> HoverPoint:
    """Out-of-ground-effect hover in still air at governed head speed (closed form): thrust
    equal to the weight, inflow ``lambda = sqrt(C_T / 2)``, and the blade lift-curve slope
    ``a = 6 C_T / (sigma (theta - 1.5 lambda))`` that makes ``hover_collective_deg`` hover
    (the calibration :mod:`sitl.heli` flies with)."""
    radius = 0.5 * p.rotor_diameter_m
    omega = p.headspeed_rpm * RPM_TO_RAD_S
    tip = omega * radius
    area = math.pi * radius * radius
    thrust = p.mass_kg * G
    c_t = thrust / (p.air_density_kgm3 * area * tip * tip)
    lam = math.sqrt(0.5 * c_t)
    sigma = p.blade_count * p.blade_chord_m / (math.pi * radius)
    theta = math.radians(p.hover_collective_deg)
    a = 6.0 * c_t / (sigma * (theta - 1.5 * lam))
    mid = 0.5 * (p.collective_max_deg + p.collective_min_deg)
    half = 0.5 * (p.collective_max_deg - p.collective_min_deg)
    c_norm = (p.hover_collective_deg - mid) / half
    pulse = 0.5 * (p.servo_max_us + p.servo_min_us) + c_norm * 0.5 * (p.servo_max_us
                                                                      - p.servo_min_us)
    return HoverPoint(rpm=p.headspeed_rpm, omega_rad_s=omega, tip_speed_mps=tip,
                      thrust_n=thrust, thrust_coefficient=c_t, inflow_ratio=lam,
                      induced_velocity_mps=lam * tip, solidity=sigma, lift_slope_per_rad=a,
                      collective_deg=p.hover_collective_deg, collective_normalized=c_norm,
                      collective_pulse_us=pulse)


#: lowest rotor height over radius Cheeseman and Bennett's ground effect is taken at (the
#: formula's pole is at z/R = 0.25; Leishman, sec. 5.7, gives it for z/R >~ 0.5)
GROUND_EFFECT_MIN_Z_OVER_R = 0.5


def ground_effect_ratio(height_m: float, radius_m: float, speed_mps: float = 0.0,
                        induced_mps: float = 1.0) -> float:
    """Thrust in ground effect over thrust out of it at the same power, after Cheeseman and
    Bennett (ARC R&M 3021, 1955; Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed.,
    sec. 5.7): ``1 / (1 - (R / 4z)^2 / (1 + (V / v_i)^2))`` for the rotor ``height_m`` above
    the ground, its radius, the airspeed ``V`` and the induced velocity ``v_i`` (the effect
    fades with speed). ``z/R`` is held at :data:`GROUND_EFFECT_MIN_Z_OVER_R` or more: 1.333
    there, 1.164 at z/R = 0.67 (the Maxi Joker on its skids), 1.016 at z/R = 2."""
    zr = max(height_m / radius_m, GROUND_EFFECT_MIN_Z_OVER_R)
    k = (0.25 / zr) ** 2
    if speed_mps > 0.0:
        k /= 1.0 + (speed_mps / max(induced_mps, 1e-3)) ** 2
    return 1.0 / (1.0 - k)


def rotor_power(rho: float, area: float, tip_speed: float, solidity: float, thrust: float,
                inflow_mps: float, cd0: float, kappa: float, advance: float = 0.0) -> float:
    """Shaft power (W) of a rotor: induced ``kappa T (V_c + v_i)`` plus profile
    ``rho A U^3 sigma Cd0 / 8 (1 + 4.65 mu^2)`` (Leishman, eqs. 3.x and 5.x; ``kappa`` the
    induced power factor, ~1.15, ``Cd0`` the blade profile drag, ~0.011, ``mu`` the advance
    ratio). ``inflow_mps`` is ``V_c + v_i`` through the disc. Nominal Maxi Joker hover:
    ``1.15 * 88.3 N * 3.76 m/s = 382 W`` induced, 387 W profile."""
    induced = kappa * thrust * inflow_mps
    profile = rho * area * tip_speed ** 3 * solidity * cd0 / 8.0 * (1.0 + 4.65 * advance * advance)
    return induced + profile


def plane_matrix(azimuths_deg: tuple[float, float, float]) -> tuple[tuple[float, ...], ...]:
    """Servo heights -> (roll, pitch, collective): the inverse of ``companion.uav.ccpm``'s mixing
    matrix (rows ``(-sin(psi_i), -cos(psi_i), 1)``), as plain floats for the per-step math."""
    inv = np.linalg.inv(ccpm.mixing_matrix(azimuths_deg))
    return tuple(tuple(float(v) for v in row) for row in inv)


def swash_plane(servos: tuple[float, float, float], p: HeliParams) -> tuple[float, float, float]:
    """Normalized servo positions -> (collective, roll, pitch) in normalized servo units.

    ``pitch > 0`` is the swash tilted forward, ``roll > 0`` tilted right (architecture.md); the
    inverse of ``n_i = collective - pitch cos(psi_i) - roll sin(psi_i)`` (``ccpm.mix``).
    """
    m = plane_matrix(p.servo_azimuth_deg)
    roll, pitch, coll = (row[0] * servos[0] + row[1] * servos[1] + row[2] * servos[2]
                         for row in m)
    return coll, roll, pitch
