# Points for a set of joints, each due at its time_from_start after header.stamp.
std_msgs/Header header
string[] joint_names
JointTrajectoryPoint[] points
