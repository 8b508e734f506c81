# The user's centre of mass (projected on the floor plane) tracked by the UKF.
# header.stamp is the gait_state stamp this estimate is for; header.frame_id is base_link.

uint8 OK=0
uint8 STALE=1             # no accepted camera measurement within the prediction horizon (a prediction
                          # through a camera gap is OK: see measured and time_since_measurement)

std_msgs/Header header
float64 x                 # position [m]
float64 y                 # position [m]
float64 v                 # speed [m/s]
float64 omega             # turn rate [rad/s]
# Row-major 4x4 covariance of (x, y, v, omega) [m^2, m^2/s, ...]; for a filter with more states, their
# marginal. Fixed size on purpose: Fast-CDR aligns an EMPTY float64[] differently from rosbags.
float64[16] covariance
bool measured             # a camera measurement was fused for this estimate
float64 time_since_measurement  # [s] since the last accepted camera measurement (inf if none yet)
uint8 status              # OK or STALE
uint32 session_id         # drawn anew each time the CoM estimator starts (never 0 from a node; 0: not known)
