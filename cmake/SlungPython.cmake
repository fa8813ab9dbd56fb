# SLUNG_PYTHON: the first python3 (PATH first) that imports numpy, h5py and
# matplotlib; the Python tests run under it and the module is built for it.
function(slung_python_has_packages result candidate)
  execute_process(COMMAND ${candidate} -c "import numpy, h5py, matplotlib"
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT rc EQUAL 0)
    set(${result} FALSE PARENT_SCOPE)
  endif()
endfunction()
find_program(SLUNG_PYTHON NAMES python3 VALIDATOR slung_python_has_packages
             DOC "Python interpreter with numpy, h5py and matplotlib")
if(NOT SLUNG_PYTHON)
  message(STATUS "No python3 with numpy, h5py and matplotlib: Python tests and module off")
endif()

set(SLUNG_HAVE_PYTHON_MODULE OFF)
if(SLUNG_BUILD_PYTHON AND SLUNG_SANITIZE)  # an ASan extension cannot load into an uninstrumented python
  message(STATUS "SLUNG_SANITIZE: building without the Python module")
elseif(SLUNG_BUILD_PYTHON AND SLUNG_PYTHON)
  set(Python3_EXECUTABLE ${SLUNG_PYTHON})
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)  # pybind11-dev
  endif()
  if(pybind11_FOUND)
    set(SLUNG_HAVE_PYTHON_MODULE ON)
  else()
    message(STATUS "pybind11 or the Python headers not found: building without the Python module")
  endif()
endif()
