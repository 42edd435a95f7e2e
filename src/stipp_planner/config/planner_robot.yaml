# Robot parameters of `stipp_planner planner` (ROS 2 params file), the README's robot recipes:
# planner.yaml's settings except the tree growth, which is anytime and batched: grow until the
# wall-time budget max_wall_time (below replanning_interval; max_iterations is no cap) or the
# variance threshold (eq. 11), 16 iterations per batched information-model call (the fastest
# batch benchmarks/bench_tree_growth.py measured), at most max_nodes nodes (memory: about
# 43 MB per 1,000 nodes on the paper's grid). Not deterministic: a plan depends on the machine's
# speed. Lockstep (repeatable) surveys use planner.yaml. Doubles need a decimal point.
/**/planner:   # any namespace
  ros__parameters:
    planner: IIG-ST                 # IIG-ST | IIG | IIG-ST-adaptive | IIG-adaptive
    seed: 0                         # replanning k uses np.random.default_rng([seed, k])
    frame_id: map
    bounds: [0.0, 500.0, 0.0, 500.0]  # [xmin, xmax, ymin, ymax] [map units]
    mission_start: -1.0             # ROS time of survey time 0 [s]; negative: 0 on sim time,
                                    # else the first pose's stamp (a wall-clock robot)
    stamp_tolerance: 1.0            # [s]
    sample_wait_timeout: 5.0        # [s wall] wait for the sample at t_k
    stale_timeout: 20.0             # [s wall] no accepted sample for this long: hold the last plan
    land_mask: ""                   # "" | ocean: land the plan may not enter
    pose_jump_tolerance: 50.0       # [map units] slack of the pose-jump check
    clearance: 0.0                  # [map units] legs keep this far from land / obstacles
    use_map: true                   # plan around the latched OccupancyGrid on `map`
    map_occupied_threshold: 65      # cells above this are blocked
    map_unknown_is_free: false      # unknown (-1) cells are blocked
    tree_z_scale: 1.0               # planner/tree markers: z = t * scale
    max_abs_value: 1.0e+6           # |value| above: sample rejected as implausible
    max_abs_coordinate: 1.0e+9      # |x|, |y| above: sample rejected as implausible
    open_ended: false               # true: replan until stopped, query grid slides with time
    query_window: 30.0              # [s] open_ended: the grid spans [t_k - this, t_k + horizon]
    fleet: ""                       # fleet: vehicles' namespaces in replanning order, e.g. "/robot_0 /robot_1"
    fleet_coordination: sequential  # fleet: sequential (plans exchanged on fleet/plan) | independent
    fleet_turn_timeout: 30.0        # [s wall] fleet: wait this long for each earlier vehicle's plan
    fleet_min_separation: -1.0      # [map units] fleet: from the others' plans; < 0: 5% of the shorter side
    max_speed: 20.0
    sampling_interval: 5.0
    replanning_interval: 10.0
    t_max: 100.0
    max_distance: .inf
    planning_horizon: 30.0
    stop_rules: [variance_threshold]
    variance_threshold: 0.15        # x outputscale, in (0, 1] (eq. 11)
    ric_threshold: 0.001
    ric_window: 30
    max_iterations: 100000000       # no iteration cap: growth is bounded by max_wall_time
    max_wall_time: 2.0              # [s wall] budget of one planning call (anytime growth)
    max_nodes: 8000                 # tree node cap per plan (root included): memory bound
    batch_size: 16                  # tree iterations per batched model call (fastest measured)
    steer: rig                      # rig | rrt (PythonRobotics RRT semantics)
    expand_distance: .inf           # [map units] longest Steer(nearest, sample) move
    near_radius: 100.0
    max_near: 4
    min_child_separation: 5.0
    pruning: true
    bound_lattice: 7
    path_length_fraction: 0.4
    path_similarity: 0.6
    spatial_lengthscale: 30.0       # Matern-3/2 x RBF, optimal priors of Fig. 3
    temporal_lengthscale: 20.0
    outputscale: 1.0
    noise_variance: 0.01
    spatial_kernel: matern
    spatial_nu: 1.5
    temporal_kernel: rbf
    grid_nx: 25                     # query grid 25 x 25 x 50
    grid_ny: 25
    grid_nt: 50
    backend: exact
    adaptive_iterations: 30
    adaptive_min_samples: 5
    max_planning_samples: 2000      # long missions: a plan uses at most the newest 2,000
    planning_window_epsilon: 0.0    # in (0, 1): also drop samples less correlated in time
    max_memory_mb: 4096.0           # refuse grids / trees whose arrays would need more [MiB]
    pose_source: pose               # pose (PoseStamped on vehicle/pose) | navsat (NavSatFix on vehicle/fix; docs/gps.md)
    datum: []                       # map origin [latitude, longitude] [deg]; required with navsat or an area
    area: ""                        # lat/lon survey area: box:LAT_MIN,LAT_MAX,LON_MIN,LON_MAX | geojson:PATH | plan:PATH
    geo_waypoints_file: ""          # with a datum: also write each plan as GeoJSON here
    output: topics                  # topics | navigate_through_poses | follow_waypoints (docs/nav2.md)
    action_name: ""                 # the action server; "": Nav2's navigate_through_poses / follow_waypoints
    goal_retry_period: 2.0          # [s wall] before resending a failed goal / between checks for a server
    goal_max_retries: 3             # resends of one plan after its goal failed
    autostart: true                 # configure + activate at start; false: a managed node (docs/nav2.md)
    sensing: nodes                  # nodes | along_legs (every reading on a leg counts)
    sample_interval: 0.0            # along_legs: [s] between readings (0: unset)
    sample_spacing: 0.0             # along_legs: [map units] between readings (0: unset)
