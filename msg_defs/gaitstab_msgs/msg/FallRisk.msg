# Gait stability decision for one LRF frame.
# header.stamp is the stamp of the newest input used; header.frame_id is base_link.

uint8 SAFE=0
uint8 FALL_RISK=1
uint8 UNKNOWN=2           # the predictor cannot vouch for the user: treat as unsafe

# Reason bits, set while state is UNKNOWN (zero otherwise).
uint32 REASON_WARMING_UP=1     # the window is not yet full
uint32 REASON_LEGS_STALE=2     # gait_state missing, late or LOST
uint32 REASON_COM_STALE=4      # com_state missing, late, or beyond the prediction horizon (STALE)
uint32 REASON_MODEL_ERROR=8    # inference failed or the model is not loaded
uint32 REASON_CLOCK_AHEAD=16   # an input stamp is ahead of this node's clock by more than max_clock_skew

std_msgs/Header header
float32 probability       # probability of fall risk in [0, 1]; NaN when not computed
uint8 state               # SAFE, FALL_RISK or UNKNOWN
uint32 reasons            # bitmask of REASON_* above
uint32 frames_in_window   # frames currently in the input window
