cmake_minimum_required(VERSION 3.16)
project(mav_replan_msgs)

find_package(ament_cmake REQUIRED)
# The ament index is read from $AMENT_PREFIX_PATH, which the Python venv holding ROS 2 (the PyPI
# ros-jazzy-* wheels) does not set: index the prefix ament_cmake was found in as well.
get_filename_component(_ament_prefix "${ament_cmake_DIR}/../../.." ABSOLUTE)
string(REPLACE ":" ";" _ament_paths "$ENV{AMENT_PREFIX_PATH}")
if(NOT _ament_prefix IN_LIST _ament_paths)
  if("$ENV{AMENT_PREFIX_PATH}" STREQUAL "")
    set(ENV{AMENT_PREFIX_PATH} "${_ament_prefix}")
  else()
    set(ENV{AMENT_PREFIX_PATH} "$ENV{AMENT_PREFIX_PATH}:${_ament_prefix}")
  endif()
endif()
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/VehicleState.msg"
  "msg/FaultInjection.msg"
  "msg/FaultEvent.msg"
  "msg/OrbitState.msg"
  "msg/PlanPhase.msg"
  "msg/Plan.msg"
  "msg/OrbitDecision.msg"
  "msg/Lockstep.msg"
  "action/Replan.action"
  DEPENDENCIES std_msgs builtin_interfaces action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# The PyPI Jazzy wheels export *__rosidl_generator_py targets whose include paths point under
# /opt/python/... of the machine that built them; drop those so the generate step compiles here.
get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _targets)
  get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_inc)
    list(FILTER _inc EXCLUDE REGEX "^/opt/python/")
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
  endif()
endforeach()
