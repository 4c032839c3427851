# A free vector in 3-D space (a direction and a size, not a position).
float64 x
float64 y
float64 z
