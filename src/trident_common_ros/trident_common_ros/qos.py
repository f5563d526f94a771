"""QoS profiles shared by every backend, so sim and driver offer identical endpoints."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# High-rate telemetry (joint_states, motor_state, markers, head_pose): reliable so bags lose
# nothing. A reliable keep-last writer still drops its oldest sample when the history is full,
# so the depth is the slack a stalled reader (the recorder splitting a file) has: 1 s at 1 kHz.
TELEMETRY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)

# What a live consumer of telemetry subscribes with (gait_node's head pose, TridentCommander):
# best effort, like rclpy's qos_profile_sensor_data, against the publishers' reliable
# TELEMETRY (the recorder takes that and loses nothing). A reliable reader that misses samples
# (its process stalled and its shared-memory port overflowed) delivers nothing newer until the
# writer's next heartbeat repairs the gap, up to 3 s later in Fast DDS; for control, a newer
# sample beats a complete history. The depth bounds how far behind a
# starved reader can fall (1 s of a 200 Hz stream; 2 s of Vicon at 100 Hz): beyond it the
# oldest samples go.
LIVE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                  reliability=ReliabilityPolicy.BEST_EFFORT,
                  durability=DurabilityPolicy.VOLATILE)

# What a live measurement node (mocap_node) subscribes to its inputs with: best effort like
# LIVE, for the same reason, but as deep as TELEMETRY. It keeps every sample of a stall (5 s of
# 200 Hz telemetry, 10 s of Vicon at 100 Hz; half that at real_time_factor 2), where LIVE's 200
# samples lose 200 Hz telemetry in half the stall that loses 100 Hz markers: the node would
# measure a pulse onset from the sample before the gap, early, with no frame missing to flag.
MEASUREMENT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)

# Batches (trident/telemetry_batch, trident/head_pose_batch): the writers keep 5 s of 20 Hz
# batches for a reliable reader; readers take them best effort as LIVE (a newer batch beats a
# repaired gap) and as deep, so a reader stalled for 5 s still gets every sample of the stall.
# A batch carries what 10-50 single messages did: the reader wakes once, not once a sample.
BATCH = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
BATCH_LISTENER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)

# Commands and their status: reliable, every message matters.
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

# Low-rate events (jump metrics, gait state): late joiners get the last few.
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)

DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

# /clock from the simulator (or a replay): what rclpy's own TimeSource subscribes with, so
# use_sim_time nodes receive it; only the latest time matters.
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                   reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)

# /robot_description: as robot_state_publisher offers it, so RViz and Foxglove get it late.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

# trident/backend: each backend's claim, latched (LATCHED); the probe's reader is deeper, so
# the claims of several backends arriving together are all kept
# (docs/contract.md#one-backend-per-namespace).
CLAIM_LISTENER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)

# /tf and /tf_static: tf2_ros's TransformBroadcaster and StaticTransformBroadcaster profiles.
TF = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
TF_STATIC = LATCHED
# tf2_ros's static listener: deep, so the latched messages of several writers all arrive.
TF_STATIC_LISTENER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
