# One interface target for HDF5 (C, C++, high-level). FindHDF5's own targets
# do not serve: HDF5::HDF5 lacks the high-level library (H5DS, the dimension
# scales), and hdf5::hdf5_hl exists only where the C language is enabled,
# which a C++-only consumer of the installed package has not. Used by the
# build and by slungConfig.cmake.
function(slung_hdf5_target name)
  add_library(${name} INTERFACE ${ARGN})
  target_include_directories(${name} SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
  target_link_libraries(${name} INTERFACE ${HDF5_CXX_LIBRARIES} ${HDF5_HL_LIBRARIES} ${HDF5_LIBRARIES})
  target_compile_definitions(${name} INTERFACE ${HDF5_DEFINITIONS})
endfunction()
