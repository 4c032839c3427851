# Simulated time, published on /clock by a simulator or a bag player for the nodes that run
# with use_sim_time.
builtin_interfaces/Time clock
