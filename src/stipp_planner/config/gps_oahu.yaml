# A GPS survey off Waikiki, Oahu (README "On a robot", docs/gps.md): one file for every node, so all
# share one datum and so one map frame (azimuthal equidistant at the datum: x east, y north [m]).
# Give it after the node's own params file: its values win.
/**:
  ros__parameters:
    pose_source: navsat             # the vehicle's position: sensor_msgs/NavSatFix on vehicle/fix
    datum: [21.28, -157.85]         # map origin [latitude, longitude] [deg]
/**/planner:
  ros__parameters:
    area: "box:21.275,21.285,-157.855,-157.845"  # ~1.0 x 1.1 km; sets bounds, outside is blocked
    max_speed: 2.0                  # a survey boat [m/s]: 10 m per 5 s sample
    spatial_lengthscale: 30.0       # [m]
    grid_nx: 12                     # a coarser query grid: a plan in a few seconds on a small CPU
    grid_ny: 12
    grid_nt: 20
    max_iterations: 60
/**/mapper:
  ros__parameters:
    area: "box:21.275,21.285,-157.855,-157.845"
    spatial_lengthscale: 30.0
