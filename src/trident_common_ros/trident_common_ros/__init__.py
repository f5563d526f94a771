"""QoS profiles, shutdown pattern and message conversions of the Trident stack (rclpy)."""
