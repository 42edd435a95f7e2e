# One point-sensor measurement of the scalar field.
# header.stamp is the time the measurement was taken (ROS time; under use_sim_time the survey clock).
# header.frame_id is the map frame the position is expressed in.
std_msgs/Header header

float64 x               # position east in the map frame [map units: m, or km for ocean surveys]
float64 y               # position north in the map frame [map units]
float64 value           # measured scalar [field units, e.g. normalised concentration, degC]
float64 noise_variance  # variance of the additive Gaussian sensor noise [field units^2], > 0
string sensor_id        # identifier of the sensor that took the measurement
