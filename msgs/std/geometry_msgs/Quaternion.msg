# A rotation as a unit quaternion (x, y, z: the vector part; w: the scalar part).
float64 x
float64 y
float64 z
float64 w
