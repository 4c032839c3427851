# The planned balance state of the streamed gait, published on /zmp at the servo rate with the
# same header.stamp as the /joint_trajectory message of the same tick.

std_msgs/Header header
float64 zmp_x           # planned ZMP, world frame, m
float64 zmp_y
float64 desired_x       # desired ZMP
float64 desired_y
float64 com_x
float64 com_y
float64 com_z
float64 margin          # signed distance from the ZMP to the support polygon's edge, m, > 0 inside
uint8 phase             # 0 LEFT_STANCE, 1 RIGHT_STANCE, 2 DOUBLE_STANCE (biped_interfaces/Phase)
float64 gait_time       # s since the streamed gait started
