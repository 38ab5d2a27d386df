cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# TFMessage only: what /tf and /tf_static carry (the real package also holds TF2Error and the
# FrameGraph service and LookupTransform action, which nothing here uses).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
