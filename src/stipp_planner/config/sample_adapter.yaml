# sample_adapter: one standard scalar sensor + the vehicle's position -> stipp_msgs/Sample on samples.
# Remap the sensor topic: ros2 run stipp_planner sample_adapter --ros-args -r sensor:=/ctd/temperature ...
/**/sample_adapter:
  ros__parameters:
    sensor_type: std_msgs/msg/Float64   # or Float32 | sensor_msgs/msg/Temperature | FluidPressure | RelativeHumidity | Illuminance
    pose_source: pose               # pose (PoseStamped on vehicle/pose) | navsat (NavSatFix on vehicle/fix)
    datum: []                       # map origin [latitude, longitude] [deg]; required with navsat
    frame_id: map
    noise_variance: 0.01            # for types without a variance (or variance 0 = unknown) [field units^2]
    max_pose_gap: 1.0               # a reading needs a position within this on both sides [s]
    stamp_tolerance: 1.0            # readings stamped further ahead of the clock are rejected [s]
    sensor_id: ""                   # '': the resolved sensor topic
    samples_reliable: false         # default best effort + volatile, like a driver
