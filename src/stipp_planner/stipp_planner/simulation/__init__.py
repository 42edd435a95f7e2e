"""The simulation wing: headless simulated surveys, single vehicle and fleets, and ``survey``.

Booth & Carpin, Sec. "Experimental setting": the receding-horizon survey of a simulated world
(the advection-diffusion field, the ocean scenario, a user's own raster) by the robot's planner
(:mod:`stipp_planner.planning`), with the simulator's vehicle and sensor
(``stipp_field_sim``) instead of ROS. It sits above ``planning/`` and imports it; ``planning/``
runs on a robot and never imports this wing, the simulator or the experiments
(``tests/lint/test_robot_side_imports.py``). Plain Python: nothing here imports rclpy.
"""
