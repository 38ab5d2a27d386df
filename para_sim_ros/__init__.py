"""para_sim_ros: airdrop stick simulation (paper Eq. 1-6) with ROS 2 nodes, MCAP recording and analysis."""
