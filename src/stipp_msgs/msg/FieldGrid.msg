# A scalar field on a regular spatial grid at one field time: a posterior map or a ground-truth snapshot.
# Cell (row, col) has its centre at (origin_x + (col + 0.5) * resolution, origin_y + (row + 0.5) * resolution_y).
std_msgs/Header header          # stamp: when the grid was computed; frame_id: map frame

float64 origin_x                # x of the grid's lower-left corner [map units]
float64 origin_y                # y of the grid's lower-left corner [map units]
float64 resolution              # cell width along x [map units]
float64 resolution_y            # cell height along y [map units]; 0 means square cells (= resolution)
uint32 width                    # number of columns (cells along x) [cells]
uint32 height                   # number of rows (cells along y) [cells]
float64 field_time              # survey time the grid describes [s of survey time, ROS time]
float32[] mean                  # mean per cell, row-major, height*width values [field units]; NaN = masked (land)
float32[] variance              # variance per cell, row-major [field units^2]; empty for ground truth; NaN = masked
