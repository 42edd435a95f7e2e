"""Planning: the IIG-ST tree, stopping rules, path selection, baselines, receding horizon.

Booth & Carpin, Methods D-G (Informative Planning, Information Functions / Algorithm 1,
Convergence criterion, Path selection and planning) and Experimental setting. Plain Python:
nothing here imports rclpy.
"""
