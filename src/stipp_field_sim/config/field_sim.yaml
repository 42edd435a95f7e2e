# Default parameters of `stipp_field_sim field_sim` (ROS 2 params file; paper settings,
# Booth & Carpin Sec. "Experimental setting"). Doubles must be written with a decimal point.
# 1 survey time unit = 1 s of ROS time; field_sim publishes /clock, so run the other nodes
# with use_sim_time:=true.
/**/field_sim:   # any namespace
  ros__parameters:
    scenario: advection_diffusion   # advection_diffusion | ocean | netcdf (ocean, netcdf: km,
                                    # days; set t_max, max_speed and the intervals to match:
                                    # `survey --netcdf F --variable V --write-params P` writes
                                    # them for every node, derived from your raster)
    netcdf: ""                      # scenario netcdf: your CF NetCDF raster file
    variable: ""                    # scenario netcdf: its data variable (e.g. chlor_a)
    bbox: [.nan, .nan, .nan, .nan]  # scenario netcdf: [lon0, lon1, lat0, lat1] [deg]; NaN: all
    start_date: ""                  # scenario netcdf: survey t = 0 (ISO date); "": first raster
    end_date: ""                    # scenario netcdf: last time kept; "": last raster
    time_spacing_days: 0.0          # scenario netcdf: override the rasters' spacing [days]
                                    # (a wrong time axis); 0: as decoded
    resample_days: 0.0              # scenario netcdf: resample in time [days]; 0: native times
    static_days: 0.0                # scenario netcdf: a single raster held constant this long
                                    # [days]; 0: a single raster is an error
    fill_value: .nan                # scenario netcdf: one more fill sentinel (missing data);
                                    # .nan: none (-999, -9999, -32768, 9.96921e36 are anyway)
    seed: 0                         # sensor noise: np.random.default_rng(seed)
    field_seed: 0                   # advection-diffusion perturbation seed
    planner: IIG-ST                 # recorded in survey/config only
    noise_variance: 0.01            # sensor noise variance [field units^2]
    clock_mode: lockstep            # lockstep (deterministic) | realtime
    vehicle_input: waypoints        # waypoints (topic) | navigate_through_poses | follow_waypoints (Nav2 actions)
    realtime_factor: 1.0            # realtime mode: sim s per wall s
    lockstep_timeout: 30.0          # [s wall] wait for the plan of t_k, then keep the last one
    planner_wait_timeout: 120.0     # [s wall] wait for a planner to appear before starting
    clock_step: 0.5                 # [s sim] step of /clock, pose and motion
    exit_when_done: false           # exit 0 at t_max
    t_max: 100.0                    # [s] survey end (paper: 100)
    sampling_interval: 5.0          # [s] (paper: 5)
    sample_interval: 0.0            # [s] between sensor readings on the legs; 0: sampling_interval
    replanning_interval: 10.0       # [s] (paper: 10)
    max_speed: 20.0                 # [map units / s] (paper: 100 per 5)
    max_distance: .inf              # [map units] distance budget (paper: none)
    start_x: .nan                   # [map units] NaN: domain centre (on land: the water
                                    # nearest it, half a step clear of land)
    start_y: .nan
    frame_id: map
    sensor_id: field_sim
    grid_nx: 25                     # ground-truth grid (paper: 25 x 25 x 50)
    grid_ny: 25
    grid_nt: 50
    # advection-diffusion: AdvectionDiffusionConfig() defaults (500 x 500 domain)
    ad_domain_size: 500.0
    ad_resolution: 250              # solver cells per side
    ad_output_resolution: 125       # stored cells per side
    ad_substeps: 5
    ad_dt: 1.0                      # [s] between stored frames
    use_cache: true                 # cache the simulated field on disk
    max_memory_mb: 4096.0           # refuse a world whose arrays would need more [MiB]
    clearance: 0.0                  # [map units] legs keep this far from land
    robots: 1                       # vehicles; N > 1: namespaces robot_0 .. robot_{N-1}, circle starts
