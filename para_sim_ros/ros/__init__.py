"""rclpy adapters only: simulator, monitor and recorder nodes, message conversion (no physics)."""
