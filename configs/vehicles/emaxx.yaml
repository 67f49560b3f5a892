# Traxxas E-Maxx (3903/3905 class) Ackermann truck for sitl.rover.Rover.
# Units are in the field names. See sitl/vehicle_params.py (RoverParams) and sitl/rover.py.
kind: vehicle_model
model: rover
name: Traxxas E-Maxx
params:
  # Axle to axle, 13.2 in (Traxxas spec); the ~0.52 m overall length is not the wheelbase.
  wheelbase_m: 0.335
  max_steer_deg: 30.0          # front-wheel lock at 1000 / 2000 us
  steer_rate_deg_s: 300.0      # wheel slew rate of a 0.15 s/60 deg servo through the linkage
  max_speed_fwd_mps: 10.0      # stock brushed motors, 2x 7-cell NiMH, stock gearing
  max_speed_rev_mps: 4.0       # the ESC limits reverse power
  speed_tau_s: 0.5             # first-order response of speed to the ESC command
  max_accel_mps2: 6.0          # traction limit on dirt/grass
  brake_decel_mps2: 8.0        # full brake (full reverse stick while rolling forward)
  coast_decel_mps2: 2.5        # ESC drag brake + rolling resistance at neutral ...
  coast_tau_s: 1.0             # ... plus a speed-proportional part
  stop_speed_mps: 0.05         # below this the ESC treats the truck as stopped
  esc_deadband_us: 25.0        # neutral band either side of 1500 us
  reverse_requires_neutral: false   # true: Traxxas double tap (brake, neutral, then reverse)
  lateral_accel_max_mps2: 8.0  # tyre grip; above it the truck understeers
  steering_channel: 1
  throttle_channel: 3
sensors:
  # u-blox NEO-M8N without corrections (2.5 m CEP, NEO-M8 data sheet UBX-15031086); its error
  # is mostly common to every receiver of the field (sitl/gnss.py, docs/environment.md).
  gps: {class: standard, rate_hz: 5.0, velocity_noise_mps: 0.05}
  imu: {rate_hz: 50.0, accel_noise_mps2: 0.08, gyro_noise_rad_s: 0.004}
  compass: {rate_hz: 50.0, heading_noise_rad: 0.02, heading_bias_std_rad: 0.02}
  baro: {rate_hz: 20.0, noise_m: 0.15, drift_m_per_sqrt_s: 0.005}
