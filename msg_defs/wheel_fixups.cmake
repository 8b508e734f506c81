# Shared by the packages under msg_defs/, built against the ROS 2 Jazzy PyPI wheels in a Python venv.
# The wheels' exported *__rosidl_generator_py targets carry the include path of the machine the wheels
# were built on (/opt/python/...). gaitstab_point_wheel_targets_at_this_python(pkg...) points them at this
# interpreter's headers instead (a no-op for a target that does not exist, e.g. on a system ROS install).
function(gaitstab_point_wheel_targets_at_this_python)
  foreach(_pkg ${ARGN})
    set(_tgt ${_pkg}::${_pkg}__rosidl_generator_py)
    if(TARGET ${_tgt})
      get_target_property(_inc ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
      if(_inc)
        list(FILTER _inc EXCLUDE REGEX "^/opt/python/")
      else()
        set(_inc "")
      endif()
      list(APPEND _inc ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
      set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
    endif()
  endforeach()
endfunction()
