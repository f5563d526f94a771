# One triangular joint-angle pulse (docs/model.md#command).
# Joint 2 is always commanded mirrored: gamma2_c = -gamma_c.
std_msgs/Header header       # stamp: when the pulse was issued; frame_id unused
uint32 id                    # caller-chosen pulse id, echoed in PulseStatus
float64 gamma_max            # peak commanded joint angle [rad], > 0, <= joint limit
float64 omega_c              # compression rate [rad/s], signed: + bends links 1-2 convex left (jump goes left)
float64 omega_e              # extension rate [rad/s], > 0
float64 rest_time            # rest after extension [s], >= 0
