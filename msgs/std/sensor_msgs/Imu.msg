# An inertial measurement unit's reading. The orientation is the sensor frame's in a fixed frame
# (z up); the angular velocity (rad/s) and the linear acceleration (m/s^2) are in the sensor
# frame. A covariance whose first element is -1 says that quantity is not given; all zeros:
# unknown.
std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
