# One calibrated force estimate of a pipette-aspirated membrane force probe,
# published by bfp_force_node for every piezo sample. SI units throughout.
# Pulling force is positive (it lengthens the cell), pushing force negative.

# status: why an estimate is what it is (valid tells whether to use it).
uint8 OK=0                  # estimate computed as configured
uint8 PAST_FORCE_MAXIMUM=1  # deflection beyond the model's force maximum / domain
uint8 TIER_FALLBACK=2       # the configured tier could not meet the budget; another tier was used
uint8 NO_PRESSURE_YET=3     # no pressure message received yet; the configured default pressure was used
uint8 NO_SOLUTION=4         # the solver found no shape for this deflection (force is NaN, valid false)
uint8 BAD_INPUT=5           # the input sample was unusable (NaN, missing joint, bad pressure)

# stamp: the stamp of the piezo sample this estimate belongs to.
std_msgs/Header header

float64 deflection         # cell deflection dD = D - D0 (m); with a series transducer the cell's own part
float64 force              # axial force f (N), pulling positive
float64 contact_radius     # contact radius Rc (m)
float64 stiffness          # local stiffness df/dD at this deflection (N/m)
float64 tension            # membrane tension sigma (N/m)
float64 curvature_radius   # radius R of the free spherical part of the cell (m)
float64 projection_length  # projection length Lp of the aspirated part (m)
float64 pressure           # suction pressure dp used (Pa), positive when sucking
string tier                # model tier used: linear, table or exact
float64 error_bound        # bound on the relative force error of the tier used (1): force_error / |force|
float64 force_error        # bound on the absolute force error of the tier used (N); near f = 0 the relative bound says nothing
float64 force_uncertainty  # calibration uncertainty of force (N, 1 sigma): how far the exact model's force moves within the
                           # *_sigma errors of the measured inputs (geometry, pressure offset, ...); systematic (the same
                           # error for every sample of a session, it does not average away); never mixed with force_error,
                           # the tier's numerical bound; NaN when no *_sigma is set
bool valid                 # true when force is finite and trustworthy
uint8 status               # one of the constants above
string message             # human-readable detail when status is not OK
