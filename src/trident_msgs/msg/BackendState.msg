# The backend's state, for control nodes and tools: published on every change and as a
# heartbeat (HEARTBEAT_PERIOD), latched (reliable, transient local, depth 1), so that a node
# that acts a few times a second needs no 200-1000 Hz telemetry to know whether it may send
# pulses (docs/contract.md#backend-topics).
float64 HEARTBEAT_PERIOD=0.5 # [s] wall time between two publications without a change

std_msgs/Header header       # stamp: the backend's clock at publication
bool enabled                 # motors enabled (driving)
bool estop                   # emergency stop latched; cleared by /trident/enable
bool ready                   # the backend takes pulses (sim: always; driver: active, link up)
string state                 # what it is doing, e.g. "ready", "link lost: no frame for 0.6 s"
float64 bus_voltage          # supply voltage [V] at the last sample
