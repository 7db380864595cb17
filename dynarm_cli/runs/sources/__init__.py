"""One adapter per source of a recorded run: dynarm MCAP logs, ROS 1 and ROS 2 bags."""
