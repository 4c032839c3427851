# A span of time in seconds and nanoseconds.
int32 sec
uint32 nanosec
