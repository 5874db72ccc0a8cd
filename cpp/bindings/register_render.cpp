// Bindings: Scene.render(camera, ...) -> buffers + stats; progress called with the GIL held.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "array_util.hpp"
#include "cdray/render.hpp"
#include "results.hpp"
#include "scene_holder.hpp"

namespace cdray::bindings {

namespace {

PyRenderBuffers render_scene(const PyScene& self, const Camera& camera, const std::string& algorithm,
                             const std::vector<std::string>& outputs, int threads, const py::object& progress,
                             int samples, bool jitter, std::uint64_t seed, bool clip_to_objects, bool coherence,
                             const std::vector<std::int32_t>& color_labels, const std::vector<float>& colors,
                             double ambient, double interval, int tile) {
    RenderRequest req;
    req.algorithm = parse_algorithm(algorithm);
    for (const std::string& o : outputs) {
        if (o == "depth")
            req.depth = true;
        else if (o == "position")
            req.position = true;
        else if (o == "normal")
            req.normal = true;
        else if (o == "label")
            req.label = true;
        else if (o == "steps")
            req.steps = true;
        else if (o == "shaded")
            req.shaded = true;
        else
            throw InvalidArgument("unknown output '" + o + "'; expected one of " + join_names(kRenderOutputs));
    }
    req.threads = threads;
    req.samples = samples;
    req.jitter = jitter;
    req.seed = seed;
    req.clip_to_objects = clip_to_objects;
    req.coherence = coherence;
    req.color_labels = color_labels;
    req.colors = colors;
    req.ambient = float(ambient);
    req.tile = tile;
    const py::ssize_t W = camera.params().width, H = camera.params().height, three = 3, four = 4;
    PyRenderBuffers result;
    RenderBuffers buf;
    // Allocated with the GIL held, filled without it.
    if (req.depth) buf.depth = result.depth.emplace(std::vector<py::ssize_t>{H, W}).mutable_data();
    if (req.position) buf.position = result.position.emplace(std::vector<py::ssize_t>{H, W, three}).mutable_data();
    if (req.normal) buf.normal = result.normal.emplace(std::vector<py::ssize_t>{H, W, three}).mutable_data();
    if (req.label) buf.label = result.label.emplace(std::vector<py::ssize_t>{H, W}).mutable_data();
    if (req.steps) buf.steps = result.steps.emplace(std::vector<py::ssize_t>{H, W}).mutable_data();
    if (req.shaded) buf.shaded = result.shaded.emplace(std::vector<py::ssize_t>{H, W, four}).mutable_data();
    ProgressFn fn;
    if (!progress.is_none()) {
        fn = [&progress](std::size_t done, std::size_t total) {
            py::gil_scoped_acquire gil;
            py::object r = progress(done, total);
            // None (a callback that returns nothing) means "go on"; otherwise its truth value. A
            // value whose truth raises (a numpy array of several elements) raises that error.
            if (r.is_none()) return true;
            const int truth = PyObject_IsTrue(r.ptr());
            if (truth < 0) throw py::error_already_set();
            return truth == 1;
        };
    }
    {
        py::gil_scoped_release release;
        result.stats.core = render(self.scene, camera, req, buf, fn, interval);
    }
    if (result.stats.core.cancelled) throw Cancelled("render cancelled");
    return result;
}

}  // namespace

void register_render(py::module_& m) {
    // The class was registered by register_scene; add the render method to it.
    auto cls = py::reinterpret_borrow<py::class_<PyScene>>(m.attr("Scene"));
    cls.def("render", &render_scene, py::arg("camera"), py::arg("algorithm") = "cd",
            py::arg("outputs") = name_list(kDefaultRenderOutputs), py::arg("threads") = 0,
            py::arg("progress") = py::none(), py::arg("samples") = 1, py::arg("jitter") = true, py::arg("seed") = 0,
            py::arg("clip_to_objects") = true, py::arg("coherence") = true,
            py::arg("color_labels") = std::vector<std::int32_t>{}, py::arg("colors") = std::vector<float>{},
            py::arg("ambient") = 0.15f, py::arg("interval") = 0.1, py::arg("tile") = 32,
            "Render from a camera; returns RenderBuffers (the buffers asked for, the others None) and its stats.\n"
            "Raises Cancelled when progress returned False.");
}

}  // namespace cdray::bindings
