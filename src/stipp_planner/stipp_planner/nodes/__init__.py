"""ROS 2 nodes of stipp_planner: thin wrappers that convert messages and call the core.

Booth & Carpin, Methods (receding-horizon planning, Sec. "Path selection and planning") run as a
node graph; the node-graph contract is ``docs/graph.md`` (topics, QoS, lockstep protocol).

* :mod:`~stipp_planner.nodes.mapper_node` (``mapper``): the spatiotemporal posterior from
  ``samples``; publishes ``posterior``, ``gp/hyperparameters``, ``training_set``; serves
  ``query_posterior``.
* :mod:`~stipp_planner.nodes.planner_node` (``planner``): IIG-ST / IIG / IIG-ST-adaptive
  replanning from ``samples`` and ``vehicle/pose``; publishes ``waypoints``, ``goal_pose``,
  ``planner/tree``, ``planner/status``.
* :mod:`~stipp_planner.nodes.coverage_node` (``coverage``): circle / lemniscate / lawnmower
  baselines on the same topics.
* :mod:`~stipp_planner.nodes.common`: sample admission and rejection counters shared by them.
"""
