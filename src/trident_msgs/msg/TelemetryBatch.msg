# Consecutive telemetry samples: the joint and motor values of the same samples as on
# /joint_states and /trident/motor_state, in one message per batch period, for a consumer that
# needs every sample but not one wake-up per sample (docs/contract.md#batches). Sample i's
# values for joint (or motor) j are at index 2 * i + j of the per-joint arrays.
std_msgs/Header header            # stamp: the last sample's
builtin_interfaces/Time[] stamps  # each sample's stamp, as on /joint_states
float64[] position                # [rad] relative joint angles gamma1, gamma2 per sample
float64[] velocity                # [rad/s] joint rates per sample
float64[] effort                  # [N*m] joint torques per sample
float64[] current                 # [A] motor currents per sample
float64[] duty                    # [-1..1] PWM duty per sample
float64[] bus_voltage             # [V] supply voltage, one per sample
