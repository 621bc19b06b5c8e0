"""PyBullet stand-in for the hardware of a multi-arm cell, and a ROS-free closed-loop runner."""
