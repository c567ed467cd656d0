# @MODEL@: mechgen export (@PRECISION@). A static (or, with BUILD_SHARED_LIBS, shared) library, its headers, a
# CMake package (find_package(@MODEL@) -> @MODEL@::@MODEL@) and a pkg-config file; the example controller.
cmake_minimum_required(VERSION 3.13)
project(@MODEL@ VERSION 1.0 LANGUAGES C)

option(@PMODEL@_BUILD_EXAMPLE "Build the example controller" ON)
option(@PMODEL@_NO_FINITE_CHECKS "Compile the generated code without its NaN/inf checks" OFF)
set(@PMODEL@_MAX_JOINTS "" CACHE STRING "MG_SERIAL_IK_MAX_JOINTS (empty: the default, 16)")

include(GNUInstallDirs)
add_library(@MODEL@ @SOURCES@)
target_include_directories(@MODEL@ PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                          $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/@MODEL@>)
set(@PMODEL@_HEADERS @HEADERS@)
set_target_properties(@MODEL@ PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                                         PUBLIC_HEADER "${@PMODEL@_HEADERS}")
if(@PMODEL@_NO_FINITE_CHECKS)
  target_compile_definitions(@MODEL@ PUBLIC MECHGEN_NO_FINITE_CHECKS)
endif()
if(NOT "${@PMODEL@_MAX_JOINTS}" STREQUAL "")
  target_compile_definitions(@MODEL@ PUBLIC MG_SERIAL_IK_MAX_JOINTS=${@PMODEL@_MAX_JOINTS})
endif()
find_library(@PMODEL@_LIBM m)
if(@PMODEL@_LIBM)
  target_link_libraries(@MODEL@ PUBLIC ${@PMODEL@_LIBM})
endif()

if(@PMODEL@_BUILD_EXAMPLE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/example.c)
  add_executable(@MODEL@_example example.c)
  target_link_libraries(@MODEL@_example PRIVATE @MODEL@)
endif()

install(TARGETS @MODEL@ EXPORT @MODEL@Targets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/@MODEL@)
install(EXPORT @MODEL@Targets NAMESPACE @MODEL@:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/@MODEL@)
include(CMakePackageConfigHelpers)
configure_package_config_file(@MODEL@Config.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/@MODEL@Config.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/@MODEL@)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/@MODEL@ConfigVersion.cmake
                                 COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/@MODEL@Config.cmake ${CMAKE_CURRENT_BINARY_DIR}/@MODEL@ConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/@MODEL@)
configure_file(@MODEL@.pc.in ${CMAKE_CURRENT_BINARY_DIR}/@MODEL@.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/@MODEL@.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
