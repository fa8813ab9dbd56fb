# Install to a temporary prefix, build examples/embed against it with
# find_package(slung), and compare its output with `slung sim` of the same
# scenario (and with the installed Python module's, when it is built).
add_test(NAME install_embed
  COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR} -DSOURCE=${CMAKE_SOURCE_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_embed -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
          -DCXX=${CMAKE_CXX_COMPILER}
          "-DPYTHON_PACKAGE_DIR=$<$<BOOL:${SLUNG_HAVE_PYTHON_MODULE}>:${SLUNG_PYTHON_INSTALL_DIR}>" -DPYTHON=${SLUNG_PYTHON}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install/install_embed.cmake)
slung_seconds(_install_timeout 600)
set_tests_properties(install_embed PROPERTIES LABELS install TIMEOUT ${_install_timeout})
