# Notional position-controlled UAV (a ~2 kg quadrotor on ArduCopter) for sitl.copter.Copter: the
# convoy swarm's UAVs (paper section 4 flew notional UAVs too). Its autopilot flies velocity and
# position setpoints (GUIDED); there are no servo pulses. Units are in the field names; see
# sitl/vehicle_params.py (CopterParams) and sitl/copter.py.
kind: vehicle_model
model: copter
name: Notional quadrotor (ArduCopter GUIDED)
params:
  max_speed_mps: 10.0          # airframe limit on the horizontal velocity setpoint
  max_climb_mps: 2.5           # WPNAV_SPEED_UP class
  max_descent_mps: 1.5         # WPNAV_SPEED_DN class
  max_accel_mps2: 4.0          # ~22 deg of tilt
  max_vertical_accel_mps2: 3.0
  velocity_tau_s: 0.5          # velocity loop: 1 / PSC_VELXY_P class
  velocity_i_tau_s: 2.0        # its integrator learns a steady wind in ~2 s
  altitude_tau_s: 1.0          # altitude hold: 1 / PSC_POSZ_P
  yaw_rate_max_deg_s: 90.0
  wind_coupling_per_s: 0.3     # drag the loops do not feed forward, per s
  crash_vertical_speed_mps: 3.0
  motor_rpm: 6000.0            # reported while the motors run
# A swarm flying a few metres apart needs RTK positions (as drone light shows use): a u-blox
# ZED-F9P with RTK fixed (0.01 m + 1 ppm CEP, ZED-F9P data sheet UBX-17051259), more satellites
# from four constellations.
sensors:
  gps: {class: rtk, rate_hz: 10.0, velocity_noise_mps: 0.05, num_satellites: 24, hdop: 0.6,
        vdop: 0.9}
  imu: {rate_hz: 50.0, accel_noise_mps2: 0.1, gyro_noise_rad_s: 0.004}
  compass: {rate_hz: 10.0, heading_noise_rad: 0.02, heading_bias_std_rad: 0.02}
  baro: {rate_hz: 10.0, noise_m: 0.2, drift_m_per_sqrt_s: 0.01}
