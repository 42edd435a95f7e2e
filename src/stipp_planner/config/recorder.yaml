# Default parameters of `stipp_planner recorder` (ROS 2 params file): the survey's topics into
# <bag_dir>/<bag_name>/<bag_name>_<k>/ (a rosbag2 bag with MCAP storage per recorder run).
# Every parameter is read-only (fixed at start). Doubles must be written with a decimal point.
/**/recorder:   # any namespace
  ros__parameters:
    bag_dir: bags                   # directory of recorded surveys
    bag_name: ""                    # "" = survey_<date>_<time>; a fixed name makes a restarted
                                    # recorder continue into split k + 1 of the same survey
    streams: [samples, vehicle/pose, ground_truth, waypoints, goal_pose, posterior,
              gp/hyperparameters, planner/status, survey/config,
              planner/tree, map_view/mean, map_view/std, map_view/mean_image,  # the views
              map_view/std_image, map_view/samples, map_view/mean_variance]  # (visualisation.md)
    record_clock: false             # also record /clock
    flush_interval: 1.0             # [s wall] what a SIGKILL can lose at most
    chunk_bytes: 65536              # [bytes] MCAP chunk size before it is closed
    fsync: true                     # fsync every flush (power loss too)
