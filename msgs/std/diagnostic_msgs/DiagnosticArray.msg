# The statuses of the reported parts at one time.
std_msgs/Header header
DiagnosticStatus[] status
