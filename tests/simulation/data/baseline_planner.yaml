# Planner settings of the baseline survey episodes (tests/simulation/baseline.py): the paper's
# defaults with a small tree budget that only the iteration cap ends, and a small query grid.
max_iterations: 20
max_wall_time: 600.0
grid_nx: 10
grid_ny: 10
grid_nt: 10
