# cdray._core: the pybind11 bindings (module.cpp + one register_*.cpp per area).

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 3 CONFIG REQUIRED)

file(GLOB CDRAY_REGISTER_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/register_*.cpp")
file(GLOB CDRAY_BINDING_HEADERS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.hpp")

pybind11_add_module(_core module.cpp ${CDRAY_REGISTER_SOURCES} ${CDRAY_BINDING_HEADERS})
target_link_libraries(_core PRIVATE cdray_core)
cdray_target_options(_core)

if(NOT SKBUILD)
  # Developer build: put _core*.so where PYTHONPATH=cpp/python finds it (git-ignored).
  # ($<1:...> keeps multi-config generators from appending a per-config subfolder.)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY "$<1:${CDRAY_MODULE_OUTPUT_DIR}>")
endif()
# Wheel build (scikit-build-core): the module goes into the cdray package next to its Python sources.
install(TARGETS _core LIBRARY DESTINATION cdray)
