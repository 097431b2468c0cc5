"""Plug-in: the ``ros2`` world (percepts from ROS 2 topics, primitives to ``cmd_vel``) and the
``ethobt ros2 sim`` node; docs/ros2.md. Only :mod:`ethobt.ros2.world`, :mod:`ethobt.ros2.sim`
and :mod:`ethobt.ros2.node` import rclpy (the ``[ros2]`` extra)."""
