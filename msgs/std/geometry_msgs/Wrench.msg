# A force and a moment, each a free vector in 3-D space: N and N m.
geometry_msgs/Vector3 force
geometry_msgs/Vector3 torque
