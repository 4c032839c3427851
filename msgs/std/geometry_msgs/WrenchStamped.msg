# A wrench with the time it was measured and the frame it is given in.
std_msgs/Header header
geometry_msgs/Wrench wrench
