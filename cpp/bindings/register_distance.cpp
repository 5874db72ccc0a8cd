// Bindings: the chessboard distance transform and label statistics.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "array_util.hpp"
#include "cdray/distance.hpp"
#include "cdray/prepare.hpp"

namespace cdray::bindings {

void register_distance(py::module_& m) {
    m.def(
        "chessboard_distance",
        [](py::array_t<std::uint8_t, py::array::f_style | py::array::forcecast> mask, std::int64_t max_distance) {
            if (mask.ndim() != 3) throw InvalidArgument("mask must be 3-D, got shape " + shape_str(mask));
            const Dims d{mask.shape(0), mask.shape(1), mask.shape(2)};
            py::array_t<std::int32_t, py::array::f_style> out({d.nx, d.ny, d.nz});
            const std::uint8_t* src = mask.data();
            std::int32_t* dst = out.mutable_data();
            {
                py::gil_scoped_release release;
                chessboard_distance(src, d, max_distance, dst);
            }
            return out;
        },
        py::arg("mask"), py::arg("max_distance") = -1,
        "Chessboard distance of every False voxel of a 3-D mask to the nearest True voxel (0 on True\n"
        "voxels), clamped at max_distance when it is >= 0; -1 everywhere (or max_distance) when the\n"
        "mask has no True voxel. Returns int32 in Fortran order.");

    m.def(
        "label_stats",
        [](const py::array& volume) {
            const SourceArray src = source_of(volume);
            LabelStats st;
            {
                py::gil_scoped_release release;
                st = label_stats(src);
            }
            py::array_t<std::int64_t> values(py::ssize_t(st.counts.size())), counts(py::ssize_t(st.counts.size()));
            for (size_t i = 0; i < st.counts.size(); ++i) {
                values.mutable_at(py::ssize_t(i)) = st.counts[i].first;
                counts.mutable_at(py::ssize_t(i)) = st.counts[i].second;
            }
            return py::make_tuple(values, counts);
        },
        py::arg("volume"), "Distinct values of an integer 3-D array and their voxel counts (sorted).");
}

}  // namespace cdray::bindings
