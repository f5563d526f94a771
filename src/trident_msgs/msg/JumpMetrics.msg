# Per-jump climbing metrics (one stance + one flight).
uint8 DIRECTION_VERTICAL = 0
uint8 DIRECTION_LEFT = 1
uint8 DIRECTION_RIGHT = 2

std_msgs/Header header       # stamp: time the jump was closed; frame_id: "wall"
uint32 jump_index            # 0-based jump counter
uint8 direction              # one of DIRECTION_* (sign of the lateral displacement)
float64 start_time           # jump start [s] (same clock as header.stamp, as seconds)
float64 apex_rise            # head rise from jump start to apex [m], wall +y
float64 net_rise             # head rise after re-attachment and slip [m]
float64 lateral_displacement # head lateral displacement at the apex [m], wall +x (right)
float64 slip                 # head slip down the wall after the apex [m], >= 0
float64 stance_duration      # [s]
float64 flight_duration      # [s]
float64 duration             # jump start to re-attachment [s]
float64 motor_work           # signed motor work, pulse start to apex [J]; NaN without telemetry
float64 efficiency           # M*g*apex_rise/motor_work [-] (docs/model.md#efficiency); NaN when unknown
float64 specific_resistance  # 1/efficiency [-]; NaN when unknown
uint32 gap_frames            # frames missing, occluded or interpolated within the jump
bool valid                   # false when too many gap frames: left out of summaries
