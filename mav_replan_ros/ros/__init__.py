"""ROS 2 adapters: thin nodes over the ROS-free core. ``conversions`` is the only module that
knows both the core's objects and the message types."""
