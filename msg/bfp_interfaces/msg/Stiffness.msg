# Stiffness calibration of the force probe at one suction pressure, published
# by bfp_force_node (transient local) at start, whenever the pressure moves by
# more than pressure_tolerance, and when recompute_stiffness is called.
# SI units throughout.

# stamp: when this calibration was computed.
std_msgs/Header header

float64 pressure           # suction pressure dp this calibration is for (Pa)
float64 k_eq29             # stiffness df/dD at f = 0, exact slope (Eq. 29) (N/m)
float64 k_eq30             # stiffness, second-order approximation Eq. 30 (N/m)
float64 k_evans            # stiffness of Evans et al. 1995 (N/m)
float64 tension            # membrane tension sigma at f = 0 (N/m)
float64 cell_radius        # radius R of the free spherical part at f = 0 (m)
float64 projection_length  # projection length Lp at f = 0 (m)
float64 linear_range       # deflection range where f = k_eq29 dD stays within the error budget (m)
float64 force_maximum      # largest pulling force the scene allows, f_max or f* (N)
