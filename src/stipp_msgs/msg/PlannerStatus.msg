# Outcome of one replanning call of the informative planner.
std_msgs/Header header              # stamp: survey time at which planning started

uint32 replanning_index             # 0 for the first plan of the survey, then +1 per replanning [-]
uint32 tree_size                    # nodes in the planning tree when it stopped [-]
float64 information_gain            # information gain of the chosen path [nats]
float64 predicted_mean_variance     # mean posterior variance on the query grid after the plan [field units^2]
string stop_reason                  # "variance_threshold", "ric", "max_iterations", "max_wall_time" or "budget"
float64 planning_wall_time          # wall-clock time the planning call took [s]
string planner                      # "IIG-ST", "IIG", "IIG-ST-adaptive" or a coverage pattern name
string message                      # human-readable note, e.g. why the last plan is being held
