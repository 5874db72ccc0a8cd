#include "cdray/common.hpp"

#include <sstream>

namespace cdray {

std::string format_double(double v) {
    std::ostringstream os;
    os.precision(17);
    os << v;
    return os.str();
}

Mode parse_mode(const std::string& s) {
    if (s == "zero_order") return Mode::ZeroOrder;
    if (s == "trilinear_center") return Mode::TrilinearCenter;
    if (s == "trilinear_vertex") return Mode::TrilinearVertex;
    if (s == "smooth") return Mode::Smooth;
    throw InvalidArgument("unknown mode '" + s +
                          "'; expected 'zero_order', 'trilinear_center', 'trilinear_vertex' or 'smooth'");
}

Algorithm parse_algorithm(const std::string& s) {
    if (s == "fvt") return Algorithm::FVT;
    if (s == "cd") return Algorithm::CD;
    if (s == "cd_tabulated") return Algorithm::CDTabulated;
    if (s == "cd_scaled") return Algorithm::CDScaled;
    if (s == "octree") return Algorithm::Octree;
    throw InvalidArgument("unknown algorithm '" + s +
                          "'; expected 'fvt', 'cd', 'cd_tabulated', 'cd_scaled' or 'octree'");
}

const char* mode_name(Mode m) {
    switch (m) {
        case Mode::ZeroOrder:
            return "zero_order";
        case Mode::TrilinearCenter:
            return "trilinear_center";
        case Mode::TrilinearVertex:
            return "trilinear_vertex";
        case Mode::Smooth:
            return "smooth";
    }
    return "?";
}

const char* algorithm_name(Algorithm a) {
    switch (a) {
        case Algorithm::FVT:
            return "fvt";
        case Algorithm::CD:
            return "cd";
        case Algorithm::CDTabulated:
            return "cd_tabulated";
        case Algorithm::CDScaled:
            return "cd_scaled";
        case Algorithm::Octree:
            return "octree";
    }
    return "?";
}

}  // namespace cdray
