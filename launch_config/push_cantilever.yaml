# Red cell pushed against the flat of an AFM cantilever (the paper's Fig. 4):
# free contact radius, area stretch (the same cell is used at several
# pressures, K_A = 500 mN/m), and the cantilever (k = 7.1 pN/nm) in series,
# so the piezo displacement is dD + f/k.
/**:  # every node that reads this file, in any namespace (ROS 2 rules); the CLI takes it too
  ros__parameters:
    contact: free
    pipette_radius: 1.25e-6
    cell_radius: 3.0e-6
    contact_radius: 0.75e-6
    projection_length: 4.0e-6
    reference_pressure: 245.16625
    pressure: 245.16625
    area_modulus: 0.5
    adhesion_energy: 0.0
    series_stiffness: 7.1e-3
    tier: auto
    error_budget: 1.0e-3
    piezo_joint: ""
    piezo_zero: 0.0
    piezo_sign: -1.0            # the piezo advances the pipette towards the cantilever
    pressure_offset: 0.0
    pressure_tolerance: 1.0e-3
    pressure_time_constant: 0.0  # s, low-pass of the measured suction; 0 = off
    input_qos: reliable          # or sensor_data, for a driver that publishes best effort (REP 2003)
