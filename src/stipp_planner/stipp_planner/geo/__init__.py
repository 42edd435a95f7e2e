"""Geodesy for GPS vehicles: a datum's local map frame, fixes, survey areas, WGS-84 output.

Pure Python on pyproj and shapely (no rclpy, no hand-written geodesy): ``docs/gps.md``. The map
frame of a GPS survey is pyproj's azimuthal equidistant projection at a ``datum`` (latitude,
longitude), x east and y north in metres (:mod:`~stipp_planner.geo.datum`).
"""
