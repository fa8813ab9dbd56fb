# slung::core (scenario, dynamics, simulation, metrics, UUB) and slung::sweep
# (designs, runner, HDF5) for find_package(slung); the CLI and analysis/.
include(CMakePackageConfigHelpers)

add_library(slung_core INTERFACE)
target_link_libraries(slung_core INTERFACE slung_sim)
add_library(slung::core ALIAS slung_core)
add_library(slung::sweep ALIAS slung_sweep)
foreach(t options scenario dynamics sim io sweep core)
  set_target_properties(slung_${t} PROPERTIES EXPORT_NAME ${t})
endforeach()

set(SLUNG_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/slung)
install(TARGETS slung_options slung_scenario slung_dynamics slung_sim slung_io slung_sweep slung_core
        EXPORT slungTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(EXPORT slungTargets NAMESPACE slung:: DESTINATION ${SLUNG_CMAKE_DIR})
configure_package_config_file(cmake/slungConfig.cmake.in ${CMAKE_BINARY_DIR}/slungConfig.cmake
                              INSTALL_DESTINATION ${SLUNG_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/slungConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/slungConfig.cmake ${CMAKE_BINARY_DIR}/slungConfigVersion.cmake
              cmake/SlungHdf5.cmake
        DESTINATION ${SLUNG_CMAKE_DIR})

# Public headers only: the MPI executor's, the tuner's, subset simulation's and the boundary search's
# libraries are not installed (the CLI links them; tune needs NLopt, which the package would have to find).
install(DIRECTORY include/slung DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN mpi.hpp EXCLUDE PATTERN tune EXCLUDE
        PATTERN subset EXCLUDE PATTERN boundary EXCLUDE)
install(FILES ${CMAKE_BINARY_DIR}/generated/slung/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/slung)

install(TARGETS slung RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY analysis/ DESTINATION ${CMAKE_INSTALL_DATADIR}/slung/analysis
        PATTERN __pycache__ EXCLUDE)
