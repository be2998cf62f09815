# The Python module `handcap` (python/handcap_module.cpp, pybind11 from
# Debian's python3-pybind11) over libhandcap.so. Built into
# ${PROJECT_BINARY_DIR}/python: PYTHONPATH=build/<preset>/python.
find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG HINTS /usr/lib/cmake/pybind11)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "handcap: no Python module (needs python3-dev and python3-pybind11)")
  return()
endif()
# The module needs NumPy where it is imported; an interpreter without it (a
# pyenv or venv one found before Debian's) gets no module, and says so.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE _numpy_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _numpy_rc EQUAL 0)
  message(STATUS "handcap: no Python module (${Python3_EXECUTABLE} cannot import numpy; "
                 "python3-numpy, or -DPython3_EXECUTABLE=/usr/bin/python3)")
  return()
endif()
set(HANDCAP_PYTHON_BUILT ON PARENT_SCOPE)
set(HANDCAP_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
pybind11_add_module(handcap_python MODULE ${CMAKE_CURRENT_SOURCE_DIR}/handcap_module.cpp)
target_link_libraries(handcap_python PRIVATE handcap::handcap handcap_options)
# Debian's place for modules of its python3 (lib/python3/dist-packages under
# any prefix), with libhandcap.so found relative to it.
set(HANDCAP_INSTALL_PYTHONDIR lib/python3/dist-packages CACHE STRING
  "Where the Python module goes, relative to the prefix")
file(RELATIVE_PATH _python_to_lib ${CMAKE_INSTALL_PREFIX}/${HANDCAP_INSTALL_PYTHONDIR} ${CMAKE_INSTALL_FULL_LIBDIR})
set_target_properties(handcap_python PROPERTIES
  OUTPUT_NAME handcap
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python
  INSTALL_RPATH "$ORIGIN/${_python_to_lib}")
install(TARGETS handcap_python LIBRARY DESTINATION ${HANDCAP_INSTALL_PYTHONDIR})
