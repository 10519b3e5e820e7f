# Stiffness calibration of the force probe at one suction pressure, published
# by bfp_force_node (transient local) at start, whenever the pressure moves by
# more than pressure_tolerance, when a parameter changes, and when
# recompute_stiffness is called (then for the pressure asked for).
# SI units throughout.

# stamp: when this calibration was computed.
std_msgs/Header header

float64 pressure           # suction pressure dp this calibration is for (Pa)
float64 k_eq29             # stiffness df/dD at f = 0, exact slope (Eq. 29) (N/m)
float64 k_eq29_uncertainty # calibration uncertainty of k_eq29 (N/m, 1 sigma) from the *_sigma scene keys; NaN when none is set
float64 k_eq30             # stiffness, second-order approximation Eq. 30 (N/m)
float64 k_evans            # stiffness of Evans et al. 1995 (N/m)
float64 tension            # membrane tension sigma at f = 0 (N/m)
float64 cell_radius        # radius R of the free spherical part at f = 0 (m)
float64 projection_length  # projection length Lp at f = 0 (m)
float64 linear_range       # largest |deflection| within which k_eq29 * dD stays within 1 % of the exact force (m)
float64 force_maximum      # f_max (glued contact) or the adhesive branch's own maximum (a little above f*, Eq. 20) (N); NaN when the scene has none (free contact without adhesion)
float64 force_minimum      # the most negative force with a solution (N): the push limit (pipette face, rod wrap or projection end, whichever first)
