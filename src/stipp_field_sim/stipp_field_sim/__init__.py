"""stipp_field_sim: simulated spatiotemporal scalar fields, point sensor and vehicle for stipp.

The core modules (simulators, sensor, vehicle) are plain Python and never import rclpy;
the ROS 2 node in :mod:`stipp_field_sim.field_sim_node` is a thin wrapper around them.
"""
