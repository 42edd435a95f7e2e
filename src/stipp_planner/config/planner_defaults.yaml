# Paper defaults of the IIG-ST planner (Booth & Carpin, Sec. "Experimental setting").
# Read by stipp_planner.planning.config.load_planner_config; every key is a PlannerConfig field.
# Units: map units for distances, simulation time units for times, seconds for wall time.

# Vehicle and mission: 100 map units per 5 time units, one sample every 5, replan every 10.
max_speed: 20.0              # [map units / time unit]
sampling_interval: 5.0       # [time units]; every tree edge spans exactly one interval
replanning_interval: 10.0    # [time units]; 2 waypoints executed per plan
t_max: 100.0                 # [time units] mission time budget
max_distance: .inf           # [map units] distance budget (the paper sets none)
planning_horizon: 30.0       # [time units] how far ahead one plan looks

# Stopping (Sec. "Convergence criterion"): predicted mean posterior variance <= 0.15 (eq. 11).
stop_rules: [variance_threshold]   # subset of [variance_threshold, ric]
variance_threshold: 0.15
ric_threshold: 0.001         # IIG relative information contribution (Jadidi et al. 2019)
ric_window: 30               # RIC values averaged (IIG reference)
max_iterations: 120          # always-on cap on tree iterations per plan
max_wall_time: 2.0           # [s] always-on cap on one planning call
max_nodes: 100000            # always-on cap on tree nodes per plan (root included)
batch_size: 1                # iterations per batched model call (1: one at a time, node for node)

# Tree growth (RIG, Hollinger & Sukhatme 2014) and branch and bound.
steer: rig                   # rig | rrt (PythonRobotics RRT: near nodes connect exactly)
expand_distance: .inf        # [map units] longest Steer(nearest, sample) move; .inf: the step
near_radius: 100.0           # [map units]
max_near: 4                  # near nodes extended per iteration
min_child_separation: 5.0    # [map units]
pruning: true
bound_lattice: 7             # lattice points per axis for the branch-and-bound bound

# Vote-based path selection (Jadidi et al. 2019).
path_length_fraction: 0.4
path_similarity: 0.6

# Planning kernel (eq. 4): Matern-3/2 in space x RBF in time; optimal priors of Fig. 3.
spatial_lengthscale: 30.0    # [map units]
temporal_lengthscale: 20.0   # [time units]
outputscale: 1.0
noise_variance: 0.01
spatial_kernel: matern
spatial_nu: 1.5
temporal_kernel: rbf

# Query grid: 25 x 25 x 50 points (1/20 spatial scale), t over [0, t_max].
grid_nx: 25
grid_ny: 25
grid_nt: 50
backend: exact               # exact | love

# IIG-ST-adaptive: warm-started refit at each replanning.
adaptive_iterations: 30
adaptive_min_samples: 5

# Long missions: one replanning uses at most the newest 2,000 observations; a window
# epsilon in (0, 1) also leaves out those less correlated in time than that (0: off).
max_planning_samples: 2000
planning_window_epsilon: 0.0

# Coverage baselines: budget equal to the informed planners' median (paper: 21 obs, 1,610 units).
coverage_observations: 21
coverage_path_length: 1610.0

start: null                  # [x, y] start of the informed planners; null = domain centre

# Resource bound: a query grid / tree whose arrays would need more than this is refused [MiB].
max_memory_mb: 4096.0

# Continuous sensing (issue 29): nodes = one reading per waypoint (the paper); along_legs = every
# reading the sensor takes on a leg, sample_interval [time units] or sample_spacing [map units].
sensing: nodes
sample_interval: 0.0
sample_spacing: 0.0
