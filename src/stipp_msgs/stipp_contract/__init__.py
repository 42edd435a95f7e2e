"""stipp_contract: what every stipp node shares, installed by ``stipp_msgs`` beside the messages.

Planner, mapper, recorder, replay (``stipp_planner``) and the simulator (``stipp_field_sim``)
agree on these, and both packages depend on this one, so a robot installs the planner without
the simulator and its dependencies (NetCDF, xarray, the ocean data):

* :mod:`stipp_contract.errors`: the exception hierarchy;
* :mod:`stipp_contract.sample`: the sample type (one observation);
* :mod:`stipp_contract.segments`: the one check of a straight leg against free space;
* :mod:`stipp_contract.resources`: memory estimates of size parameters, checked before use;
* :mod:`stipp_contract.callback_guard`: the exception boundary of node callbacks;
* :mod:`stipp_contract.ros_io`: topic names, QoS profiles and overrides, message conversions,
  typed parameters and the standard node ``main`` (the only module here that imports rclpy).

Importing the package imports none of them.
"""
