# Default parameters of `stipp_planner mapper` (ROS 2 params file). The GP prior of the paper
# (Booth & Carpin, eq. 7: Matern-3/2 in space x RBF in time, l_s = 30, l_t = 20).
# Doubles must be written with a decimal point.
/**/mapper:   # any namespace
  ros__parameters:
    frame_id: map
    bounds: [0.0, 500.0, 0.0, 500.0]  # [xmin, xmax, ymin, ymax] [map units]
    land_mask: ""                   # "" | ocean
    use_map: true                   # reject samples on blocked cells of `map` (OccupancyGrid)
    map_occupied_threshold: 65      # cells above this are blocked
    map_unknown_is_free: false      # unknown (-1) cells are blocked
    mission_start: -1.0             # ROS time of survey time 0 [s]; negative: 0 on sim time,
                                    # else the first sample's stamp (a wall-clock robot)
    stamp_tolerance: 1.0            # [s]
    spatial_lengthscale: 30.0
    temporal_lengthscale: 20.0
    outputscale: 1.0
    noise_variance: 0.01
    spatial_kernel: matern
    spatial_nu: 1.5
    temporal_kernel: rbf
    temporal_nu: 1.5
    prior_mean: 0.0
    use_sample_noise: true          # each sample's own noise_variance
    grid_nx: 25                     # posterior grid (paper: 25 x 25)
    grid_ny: 25
    posterior_period: 1.0           # [s wall] throttle of `posterior`
    training_set_period: 1.0        # [s wall] throttle of `training_set`
    update_period: 0.01             # [s wall] block updates of the GP (p99 19 ms at 1 kHz)
    refit_period: 0.0               # [s] online refits; 0 = off
    refit_iterations: 30
    refit_min_samples: 5
    max_query_points: 100000
    bounded: false                  # bounded-cost GP for long missions (docs/reliability.md)
    fleet: ""                       # one map for a fleet: "/robot_0 /robot_1" subscribes each <ns>/samples
    bounded_epsilon: 0.001          # drop samples whose time correlation with now is below this
    bounded_merge_fraction: 0.1     # merge samples within 0.1 (l_s, l_t); 0 = no merging
    bounded_max_observations: 1500  # hard cap on the GP's observations
    max_abs_value: 1.0e+6           # |value| above: rejected as implausible (fill values, DBL_MAX)
    max_abs_coordinate: 1.0e+9      # |x|, |y| above: rejected as implausible [map units]
    max_memory_mb: 4096.0           # refuse a posterior grid that would need more [MiB]
    blas_threads: 1                 # BLAS threads (0: the library's own; more threads stall a shared CPU)
    pose_source: pose               # pose (PoseStamped on vehicle/pose) | navsat (NavSatFix on vehicle/fix; docs/gps.md)
    datum: []                       # map origin [latitude, longitude] [deg]; required with navsat or an area
    area: ""                        # lat/lon survey area: box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX | geojson:PATH | plan:PATH
    map_view: true                  # map_view/*: the posterior as OccupancyGrid, Image, PointCloud2 (docs/visualisation.md)
    map_view_period: 1.0            # [s wall] least time between two map_view updates
    map_view_mean_range: [-2.0, 2.0]  # mean drawn as OccupancyGrid 0..100 over this [field units]
    map_view_std_range: [0.0, 1.0]  # std drawn as OccupancyGrid 0..100 over this [field units]
    map_view_max_cells: 250000      # larger grids are not published on map_view (counted)
    map_view_max_samples: 100000    # newest samples in map_view/samples
    autostart: true                 # configure + activate at start; false: a managed node (docs/nav2.md)
