# Both legs and the gait phase from one laser scan.
# header.stamp is the scan's own stamp; header.frame_id is base_link.

uint8 LEFT_DOUBLE_SUPPORT=0
uint8 LEFT_STANCE_RIGHT_SWING=1
uint8 RIGHT_DOUBLE_SUPPORT=2
uint8 RIGHT_STANCE_LEFT_SWING=3

uint8 TRACKING=0          # both legs tracked
uint8 PARTIAL=1           # one leg tracked, the other coasting / occluded
uint8 LOST=2              # no usable track: leg fields are not valid

std_msgs/Header header
gaitstab_msgs/LegState left
gaitstab_msgs/LegState right
uint8 phase               # most probable gait phase (constants above)
float32[4] phase_probabilities   # IMM mode probabilities, indexed by the phase constants; sum to 1
uint8 status              # TRACKING, PARTIAL or LOST
uint32 session_id         # drawn anew each time the leg tracker starts (never 0 from a node; 0: not known):
                          # a change means the tracker restarted, and a consumer must not join data across it
