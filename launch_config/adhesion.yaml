# Cell adhering to a flat surface (adhesion energy 2 uJ/m^2): Young-Dupre
# contact angle, pulling allowed up to the unbinding bound f* (Eq. 20).
/**:  # every node that reads this file, in any namespace (ROS 2 rules); the CLI takes it too
  ros__parameters:
    contact: free
    pipette_radius: 1.25e-6
    cell_radius: 3.0e-6
    contact_radius: 0.75e-6
    projection_length: 4.0e-6
    reference_pressure: 245.16625
    pressure: 245.16625
    area_modulus: 0.0
    adhesion_energy: 2.0e-6
    series_stiffness: 0.0
    tier: auto
    error_budget: 1.0e-3
    piezo_joint: ""
    piezo_zero: 0.0
    piezo_sign: 1.0
    pressure_offset: 0.0
    pressure_tolerance: 1.0e-3
    pressure_time_constant: 0.0  # s, low-pass of the measured suction; 0 = off
    input_qos: reliable          # or sensor_data, for a driver that publishes best effort (REP 2003)
