# The steer goal gait_node is following and its planned path, for visualization and bags.
# Published on every new plan and when the goal ends (active = false, the rest empty).
std_msgs/Header header               # frame "wall"
bool active                          # a goal is being followed
geometry_msgs/Point target           # target head position [m] (z ignored)
float64 tolerance                    # [m]
trident_msgs/Obstacle[] obstacles
geometry_msgs/Point[] waypoints      # planned head positions after each segment [m], in order
string[] segments                    # the planner segment ending at each waypoint
