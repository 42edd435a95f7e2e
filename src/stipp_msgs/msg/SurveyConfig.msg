# The complete configuration of a survey, latched at its start so a recording is self-describing.
std_msgs/Header header              # stamp: survey start

string scenario                     # "advection_diffusion" or "ocean"
string planner                      # planner or coverage pattern in use
int64 seed                          # master random seed of the survey [-]
string parameters_yaml              # every parameter of every node, as a YAML document
