"""rosbag2-compatible MCAP recording (DESIGN §6): schemas, writer, and a reader that needs no rclpy."""
