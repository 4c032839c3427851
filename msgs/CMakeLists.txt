cmake_minimum_required(VERSION 3.8)
project(re_gait_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
# The action's generated types use action_msgs (GoalInfo, GoalStatus) and its UUID.
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ZmpState.msg"
  "srv/OptimizeGait.srv"
  "action/OptimizeGait.action"
  DEPENDENCIES std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
