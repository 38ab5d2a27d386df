"""Physics core (numpy only, no ROS): atmosphere, parameters, Eq. 1-5, vectorised RK4."""
