// The bound Scene object: the core Scene plus a reference to the caller's array.
#pragma once

#include <pybind11/pybind11.h>

#include "cdray/scene.hpp"

namespace cdray::bindings {

struct PyScene {
    Scene scene;
    pybind11::object source;  // gray scenes read these samples: keep them alive
};

}  // namespace cdray::bindings
