"""stipp_planner: spatiotemporal informative path planning (IIG-ST) for robots.

Booth & Carpin, "Informative path planning for scalar dynamic reconstruction using
coregionalized Gaussian processes and a spatiotemporal kernel". The core subpackages
(:mod:`~stipp_planner.gp`, :mod:`~stipp_planner.planning`, :mod:`~stipp_planner.evaluation`,
:mod:`~stipp_planner.bag`) never import rclpy; the nodes are thin wrappers around them.
"""
