"""Shared ROS-free core: SE(3) helpers, object and arm models, load distribution, trajectories, scenario config."""
