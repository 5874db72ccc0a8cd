# cdray_core: the C++ core (GLM, threads; never pybind11).

find_package(glm CONFIG)
if(NOT glm_FOUND)
  message(FATAL_ERROR
    "cdray needs GLM's CMake package (glmConfig.cmake), which was not found.\n"
    "On Debian/Ubuntu: sudo apt-get install libglm-dev\n"
    "Elsewhere: pass -Dglm_DIR=<dir containing glmConfig.cmake>.")
endif()

file(GLOB CDRAY_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
file(GLOB CDRAY_CORE_HEADERS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/cdray/*.hpp")

add_library(cdray_core STATIC ${CDRAY_CORE_SOURCES} ${CDRAY_CORE_HEADERS})
target_include_directories(cdray_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(cdray_core PUBLIC glm::glm Threads::Threads)
cdray_target_options(cdray_core)
# The ray pre-passes (prepass.hpp) vectorise only if the compiler may evaluate both sides of a
# select (a division by zero there is discarded): -fno-trapping-math, which changes no result.
if(NOT MSVC)
  set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/src/prepass.cpp" PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
endif()
