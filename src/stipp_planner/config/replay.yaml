# Default parameters of `stipp_planner replay` (ROS 2 params file): a recorded survey's samples
# and poses on a simulated /clock, into a live mapper and planner (run those with
# use_sim_time: true). Give the bag with -p bag:=bags/<survey>. Every parameter is read-only.
# Doubles must be written with a decimal point.
/**/replay:   # any namespace
  ros__parameters:
    bag: ""                         # bag directory, folder of its splits, or .mcap file
    namespace_in_bag: ""            # "" = the only survey namespace in the bag
    streams: [samples, vehicle/pose]
    rate: 1.0                       # simulated seconds per wall second
    publish_clock: true
    clock_period: 0.02              # [s wall] between /clock messages
    start_time: -1.0                # [s]; negative = the first message's stamp
    end_time: -1.0                  # [s]; negative = the last message's stamp
    wait_for_subscribers: 1         # start once `samples` has this many subscribers (0: at once)
    wait_timeout: 30.0              # [s wall]
    exit_when_done: false           # exit 0 after the last message (+ linger)
    linger: 2.0                     # [s wall]
