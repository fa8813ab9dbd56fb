# The Python package slung: slung/__init__.py around the compiled _slung.
# In the build tree it is importable with PYTHONPATH=<build>/python.
pybind11_add_module(_slung MODULE _slung.cpp)
target_link_libraries(_slung PRIVATE slung::sweep slung_tune slung_boundary slung_subset slung_warnings)
set_target_properties(_slung PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/slung)
configure_file(slung/__init__.py ${CMAKE_BINARY_DIR}/python/slung/__init__.py COPYONLY)
# The results-file reader is analysis/'s, one file for both (slung.load reads through it).
configure_file(${PROJECT_SOURCE_DIR}/analysis/slung_analysis/resultsfile.py
               ${CMAKE_BINARY_DIR}/python/slung/_resultsfile.py COPYONLY)

set(SLUNG_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where the Python package slung is installed, relative to the prefix (Debian's layout)")
install(TARGETS _slung LIBRARY DESTINATION ${SLUNG_PYTHON_INSTALL_DIR}/slung)
install(FILES slung/__init__.py DESTINATION ${SLUNG_PYTHON_INSTALL_DIR}/slung)
install(FILES ${PROJECT_SOURCE_DIR}/analysis/slung_analysis/resultsfile.py DESTINATION ${SLUNG_PYTHON_INSTALL_DIR}/slung
        RENAME _resultsfile.py)
