# Default parameters of `stipp_planner coverage` (ROS 2 params file): the paper's coverage
# baseline budget (Booth & Carpin, Sec. "Experimental setting": 21 observations, 1,610 map units).
# Start the vehicle at the pattern's first waypoint (the node logs it; circle: (425, 250)).
# Doubles must be written with a decimal point.
/**/coverage:   # any namespace
  ros__parameters:
    pattern: circle                 # circle | lemniscate | lawnmower
    frame_id: map
    bounds: [0.0, 500.0, 0.0, 500.0]
    mission_start: 0.0
    t_max: 100.0
    sampling_interval: 5.0
    replanning_interval: 10.0
    max_speed: 20.0
    coverage_observations: 21
    coverage_path_length: 1610.0
    land_mask: ""                    # "" | netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]: route around its land
