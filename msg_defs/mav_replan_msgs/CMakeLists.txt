cmake_minimum_required(VERSION 3.16)
project(mav_replan_msgs)

find_package(ament_cmake REQUIRED)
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
