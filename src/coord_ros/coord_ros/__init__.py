"""The thin ROS 2 layer shared by every node: names, QoS, stamps, conversions, parameters, input rejection."""
