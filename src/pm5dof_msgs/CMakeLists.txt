cmake_minimum_required(VERSION 3.8)
project(pm5dof_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# Building against the PyPI wheels of ROS 2 Jazzy (see README, "Set-up"): their exported
# *__rosidl_generator_py targets carry the include path of the machine that built the wheels.
# Where that path does not exist, point those targets at this machine's Python and NumPy headers.
# On a stock /opt/ros/jazzy install the paths exist and nothing here changes.
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
foreach(_dep builtin_interfaces std_msgs action_msgs unique_identifier_msgs service_msgs)
  set(_target "${_dep}::${_dep}__rosidl_generator_py")
  if(TARGET ${_target})
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    set(_missing FALSE)
    foreach(_dir IN LISTS _dirs)
      if(NOT EXISTS "${_dir}")
        set(_missing TRUE)
      endif()
    endforeach()
    if(_missing AND Python3_FOUND)
      set_target_properties(${_target} PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TaskReference.msg"
  "msg/TaskState.msg"
  "msg/LegState.msg"
  "msg/LegForce.msg"
  "msg/PlantInput.msg"
  "msg/PlantDiagnostics.msg"
  "msg/TrackingError.msg"
  "msg/JobEvent.msg"
  "action/Job.action"
  DEPENDENCIES std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
