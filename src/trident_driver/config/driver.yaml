# trident_driver driver_node defaults (SI units; see README.md). kp, kd and torque_constant
# default to trident_description's robot.yaml (installed motor); set them here to override.
driver_node:
  ros__parameters:
    port: /dev/trident                 # path or glob (first sorted match); udev/49-trident.rules
    min_firmware_build: 0              # oldest acceptable build (YYYYMMDD): older is FIRMWARE_OLD; 0 = any
    baudrate: 115200                   # ignored by USB CDC; used by UART/BLE bridges
    telemetry_rate: 200.0              # [Hz], 1..1000, one JointState per TELEMETRY frame
    link_timeout: 0.5                  # [s] without a valid frame -> link lost
    heartbeat_period: 0.05             # [s]; a loaded host may stall 200 ms before the 250 ms firmware watchdog trips
    reader_priority: 0                 # SCHED_FIFO priority of the reader thread, 0 = normal
    read_interval: 0.0                 # [s] between two reads; 0.002 on a loaded laptop: 1/5 less CPU, +1 ms latency
    backend_token: ''                  # claim token (bringup sets its own; '' = make one up)
