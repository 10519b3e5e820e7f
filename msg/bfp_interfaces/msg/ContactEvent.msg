# One contact cycle of a biomembrane force probe experiment (touch, hold,
# retract), published by bfp_force_node on `contact_events` when the cycle
# ends (docs/events.md gives the detector's rules). SI units
# throughout; a number that does not apply is NaN (no bond: no rupture; a
# ramp: no clamp), a stamp that does not apply is 0 (sec 0, nanosec 0).
# Forces are the model's (the tier of the estimates), pulling positive; each
# *_error is the model's bound on that value (the estimates' force_error
# carried through the mean or the fit), not the measurement noise. Each
# *_uncertainty is the calibration uncertainty of that value (1 sigma, the
# estimates' force_uncertainty carried through the mean or the fit): it is
# systematic, fully correlated between the samples and between the events of
# a session, so it is not divided by sqrt(n) and does not average away; NaN
# when no *_sigma scene key is set.

# stamp: the sample at which the cycle ended (when it was reported);
# frame_id: the input's.
std_msgs/Header header

uint32 cycle                           # 1, 2, ... in the order cycles end, since the node started
builtin_interfaces/Time contact_start  # first sample of the compressive excursion
builtin_interfaces/Time contact_end    # last sample below the baseline before the force returns to it
float64 contact_duration               # contact_end - contact_start (s)
float64 compressive_force              # impingement force, mean over its plateau (N, negative)
float64 compressive_force_error        # model bound on it (N)
float64 compressive_force_uncertainty  # calibration uncertainty of it (N, 1 sigma)
float64 contact_radius                 # the model's contact radius over that plateau (m)
bool bond                              # a tensile excursion above the bond threshold followed the contact
builtin_interfaces/Time rupture_stamp  # last loaded sample before the rupture
float64 rupture_force                  # force at the rupture (N): the ramp's fitted line there, or the clamp force
float64 rupture_force_error            # model bound on it (N)
float64 rupture_force_uncertainty      # calibration uncertainty of it (N, 1 sigma)
float64 loading_rate                   # slope of the force ramp before the rupture (or before the clamp) (N/s)
float64 loading_rate_error             # model bound on it (N/s)
float64 clamp_force                    # mean force of the plateau held before the rupture (N)
float64 clamp_force_error              # model bound on it (N)
float64 clamp_force_uncertainty        # calibration uncertainty of it (N, 1 sigma)
float64 lifetime                       # time at the clamp force until the rupture (s)
float64 noise                          # baseline noise the thresholds came from (N, standard deviation)
float64 baseline                       # baseline force level the thresholds are relative to (N)
uint32 samples                         # valid samples in the cycle
uint32 invalid_samples                 # invalid estimates skipped in the cycle
