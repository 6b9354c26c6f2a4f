# @package env.sim
# The plant of docs/model.md (buv.sim.params.SimConfig's defaults, kept equal by
# tests/test_config.py::test_sim_default_yaml_equals_simconfig_defaults). SI units.
vehicle:
  mass: 8.0          # m [kg]
  inertia_z: 0.2     # I_z [kg m^2]
  x_udot: -0.64      # X_udot [kg], surge added mass
  y_vdot: -6.9       # Y_vdot [kg], sway added mass
  n_rdot: -0.1       # N_rdot [kg m^2], yaw added inertia
  x_u: -1.0          # X_u [N s/m], linear surge damping
  y_v: -4.0          # Y_v [N s/m], linear sway damping
  n_r: -0.02         # N_r [N m s], linear yaw damping
  x_uu: -12.0        # X_|u|u [kg/m], quadratic surge damping
  y_vv: -40.0        # Y_|v|v [kg/m], quadratic sway damping
  n_rr: -0.3         # N_|r|r [N m s^2], quadratic yaw damping
  fin_offset: 0.13   # d [m], fin thrust line offset
  k_f: 0.2           # K_f [N], fin thrust at |f| = 1
  k_a: 0.0           # K_a [N s/m], inflow loss
  fin_lag: 0.5       # T_f [s], fin frequency time constant
randomization:
  enabled: false     # per-episode domain randomisation
  k_f: 0.3
  damping: 0.3
  added_mass: 0.2
  fin_lag_min: 0.3   # [s]
  fin_lag_max: 0.8   # [s]
  fin_mismatch: 0.1
camera:
  min_range: 0.1     # [m]
  max_range: 1.5     # [m]
  half_angle_deg: 50.0  # [deg]
physics_dt: 0.05     # [s] RK4 step
control_dt: 0.25     # [s] one env step
compile: false
