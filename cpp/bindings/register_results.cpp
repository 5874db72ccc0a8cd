// Bindings: the result classes (results.hpp) and the core's enums and limits, exported so that
// no other layer repeats them (docs/architecture.md).
#include <pybind11/stl.h>

#include "array_util.hpp"
#include "cdray/scene.hpp"
#include "results.hpp"

namespace cdray::bindings {

namespace {

template <class Get>
py::tuple names(Get&& get) {
    py::list out;
    get(out);
    return py::tuple(out);
}

}  // namespace

void register_results(py::module_& m) {
    m.attr("MODES") = names([](py::list& l) {
        for (Mode x : kModes) l.append(mode_name(x));
    });
    m.attr("ALGORITHMS") = names([](py::list& l) {
        for (Algorithm x : kAlgorithms) l.append(algorithm_name(x));
    });
    m.attr("CAST_OUTPUTS") = py::tuple(py::cast(name_list(kCastOutputs)));
    m.attr("RENDER_OUTPUTS") = py::tuple(py::cast(name_list(kRenderOutputs)));
    m.attr("DEFAULT_RENDER_OUTPUTS") = py::tuple(py::cast(name_list(kDefaultRenderOutputs)));
    m.attr("MAX_SAMPLES") = kMaxSamples;
    m.attr("MAX_LABEL") = kMaxLabel;
    m.attr("MAX_VOXELS") = std::int64_t(kMaxVoxels);
    m.attr("MAX_RESOLUTION") = kMaxResolution;

    py::class_<PyHits>(m, "Hits", "What Scene.cast returns: one entry per ray (None: output not asked for).")
        .def(py::init([](std::optional<py::array> hit, OptArray<double> t, OptArray<double> position,
                         OptArray<double> normal, OptArray<std::int32_t> label, OptArray<std::int64_t> voxel,
                         OptArray<std::uint32_t> steps, OptArray<double> traversed) {
                 // Every field given holds one entry per ray: (N,), or (N, 3) for position, normal, voxel.
                 py::ssize_t n = -1;
                 auto check = [&n](const char* name, const auto& a, bool triple) {
                     if (!a) return;
                     const py::array& x = *a;
                     if (n < 0 && x.ndim() >= 1) n = x.shape(0);
                     if (x.ndim() == (triple ? 2 : 1) && x.shape(0) == n && (!triple || x.shape(1) == 3)) return;
                     throw InvalidArgument(std::string("Hits: ") + name + " has shape " + shape_str(x) +
                                           ", expected (" + std::to_string(std::max<py::ssize_t>(n, 0)) +
                                           (triple ? ", 3)" : ",)") + " (every field has one entry per ray)");
                 };
                 check("hit", hit, false);
                 check("t", t, false);
                 check("position", position, true);
                 check("normal", normal, true);
                 check("label", label, false);
                 check("voxel", voxel, true);
                 check("steps", steps, false);
                 check("traversed", traversed, false);
                 return PyHits{hit, t, position, normal, label, voxel, steps, traversed, std::max<py::ssize_t>(n, 0)};
             }),
             "Hits(hit, t, position, normal, label, voxel, steps, traversed): each field None or one entry per\n"
             "ray, (N,) or, for position, normal and voxel, (N, 3); a ValueError names a field that differs.",
             py::arg("hit") = py::none(), py::arg("t") = py::none(), py::arg("position") = py::none(),
             py::arg("normal") = py::none(), py::arg("label") = py::none(), py::arg("voxel") = py::none(),
             py::arg("steps") = py::none(), py::arg("traversed") = py::none())
        .def_readonly("hit", &PyHits::hit, "(N,) bool")
        .def_readonly("t", &PyHits::t, "(N,) float64, inf on a miss; hit point = origin + t * direction")
        .def_readonly("position", &PyHits::position, "(N, 3) float64 world, NaN on a miss")
        .def_readonly("normal", &PyHits::normal, "(N, 3) float64 unit world normal out of the object, NaN on a miss")
        .def_readonly("label", &PyHits::label, "(N,) int32, 0 on a miss")
        .def_readonly("voxel", &PyHits::voxel, "(N, 3) int64 cell holding the hit, -1 on a miss")
        .def_readonly("steps", &PyHits::steps, "(N,) uint32 cells the traversal examined")
        .def_readonly("traversed", &PyHits::traversed, "(N,) float64 index-space length the traversal covered")
        .def("__len__", [](const PyHits& h) { return h.n; });

    py::class_<PyRenderStats>(m, "RenderStats", "What a render did (see docs/api.md).")
        .def(py::init<>())
        .def_property_readonly("pixels", [](const PyRenderStats& s) { return s.core.pixels; })
        .def_property_readonly(
            "rays_cast", [](const PyRenderStats& s) { return s.core.rays_cast; }, "rays traversed (all samples)")
        .def_property_readonly(
            "rays_culled", [](const PyRenderStats& s) { return s.core.rays_culled; },
            "of those, rays that missed the 1-cell box: no traversal")
        .def_property_readonly(
            "rays_skipped", [](const PyRenderStats& s) { return s.core.rays_skipped; },
            "rays certified as misses by ray coherence, never cast")
        .def_property_readonly(
            "rays_leapt", [](const PyRenderStats& s) { return s.core.rays_leapt; },
            "cast rays that started at their block's certified depth")
        .def_property_readonly("witness_rays", [](const PyRenderStats& s) { return s.core.witness_rays; })
        .def_property_readonly("witness_certified", [](const PyRenderStats& s) { return s.core.witness_certified; })
        .def_property_readonly(
            "steps", [](const PyRenderStats& s) { return s.core.steps; },
            "traversal steps of all cast rays and witnesses")
        .def_property_readonly("coherence_radius", [](const PyRenderStats& s) { return s.core.coherence_radius; })
        .def_property_readonly("coherence_block", [](const PyRenderStats& s) { return s.core.block; })
        .def_property_readonly("seconds", [](const PyRenderStats& s) { return s.core.seconds; })
        .def_readwrite("prepare_seconds", &PyRenderStats::prepare_seconds)
        .def(
            "__add__",
            [](const PyRenderStats& a, const PyRenderStats& b) {
                // The stats of two renders together (the add-on merges the volumes of one camera).
                PyRenderStats s = a;
                s.core.pixels += b.core.pixels;
                s.core.rays_cast += b.core.rays_cast;
                s.core.rays_culled += b.core.rays_culled;
                s.core.rays_skipped += b.core.rays_skipped;
                s.core.rays_leapt += b.core.rays_leapt;
                s.core.witness_rays += b.core.witness_rays;
                s.core.witness_certified += b.core.witness_certified;
                s.core.steps += b.core.steps;
                s.core.seconds += b.core.seconds;
                if (a.core.coherence_radius != b.core.coherence_radius) s.core.coherence_radius = -1;
                if (a.core.block != b.core.block) s.core.block = 0;
                s.prepare_seconds += b.prepare_seconds;
                return s;
            },
            py::is_operator())
        .def("__repr__", [](const PyRenderStats& s) {
            return "RenderStats(pixels=" + std::to_string(s.core.pixels) +
                   ", rays_cast=" + std::to_string(s.core.rays_cast) +
                   ", rays_skipped=" + std::to_string(s.core.rays_skipped) + ", steps=" + std::to_string(s.core.steps) +
                   ", seconds=" + std::to_string(s.core.seconds) + ")";
        });

    py::class_<PyRenderBuffers>(m, "RenderBuffers",
                                "What _core.Scene.render returns: the buffers asked for (None otherwise) and stats.")
        .def_readonly("shaded", &PyRenderBuffers::shaded)
        .def_readonly("depth", &PyRenderBuffers::depth)
        .def_readonly("position", &PyRenderBuffers::position)
        .def_readonly("normal", &PyRenderBuffers::normal)
        .def_readonly("label", &PyRenderBuffers::label)
        .def_readonly("steps", &PyRenderBuffers::steps)
        .def_readonly("stats", &PyRenderBuffers::stats);
}

}  // namespace cdray::bindings
