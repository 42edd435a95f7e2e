# Ocean-scenario overrides for every node of a survey (ROS 2 params file), loaded after the
# defaults by survey.launch.py when scenario:=ocean. Booth & Carpin, Sec. "Ocean particulate
# mapping scenario", as stipp_planner.experiments.suites.ocean_scenario sets it: map in km,
# time in days (1 day = 1 s of ROS time), weekly samples, replanning every two weeks, half a
# year, a Wave Glider at 330 km per week; the default ocean field's domain and land mask.
# Doubles must be written with a decimal point.
/**/field_sim:
  ros__parameters:
    scenario: ocean
    t_max: 182.0
    sampling_interval: 7.0
    replanning_interval: 14.0
    max_speed: 47.142857142857146   # 330 km / 7 days
    clock_step: 1.0
    start_x: 741.2913650547335      # domain centre [km] (water)
    start_y: 525.0870593381978
/**/mapper:
  ros__parameters:
    bounds: [0.0, 1482.582730109467, 0.0, 1050.1741186763957]
    land_mask: ocean
    spatial_lengthscale: 100.0
    temporal_lengthscale: 100.0
/**/planner:
  ros__parameters:
    bounds: [0.0, 1482.582730109467, 0.0, 1050.1741186763957]
    land_mask: ocean
    t_max: 182.0
    sampling_interval: 7.0
    replanning_interval: 14.0
    max_speed: 47.142857142857146
    planning_horizon: 42.0
    near_radius: 330.0
    min_child_separation: 16.5
    max_iterations: 100
    spatial_lengthscale: 100.0
    temporal_lengthscale: 100.0
/**/coverage:
  ros__parameters:
    pattern: lemniscate
    bounds: [0.0, 1482.582730109467, 0.0, 1050.1741186763957]
    t_max: 182.0
    sampling_interval: 7.0
    replanning_interval: 14.0
    max_speed: 47.142857142857146
    coverage_observations: 27
    coverage_path_length: 6864.0    # 0.8 x 26 weeks x 330 km
