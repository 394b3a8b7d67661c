// What the extension was built from and against, for the provenance of every result.
// The versions are those of the headers at compile time (Debian's packages); the git
// commit is read when CMake configures the build (absent outside a checkout).
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <cholmod.h>
#include <sundials/sundials_config.h>

#include <string>

namespace py = pybind11;

#ifndef EYELENS_GIT_COMMIT
#define EYELENS_GIT_COMMIT ""
#endif
#ifndef EYELENS_GIT_DIRTY
#define EYELENS_GIT_DIRTY 0
#endif

namespace {

std::string dotted(int a, int b, int c) {
    return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
}

}  // namespace

void bind_info(py::module_& m) {
    m.def("build_info", [] {
        py::dict d;
        d["git_commit"] = std::string(EYELENS_GIT_COMMIT).empty() ? py::object(py::none())
                                                                  : py::object(py::str(EYELENS_GIT_COMMIT));
        d["git_dirty"] = static_cast<bool>(EYELENS_GIT_DIRTY);
        d["sundials"] = std::string(SUNDIALS_VERSION);
        d["suitesparse"] = dotted(SUITESPARSE_MAIN_VERSION, SUITESPARSE_SUB_VERSION, SUITESPARSE_SUBSUB_VERSION);
        d["cholmod"] = dotted(CHOLMOD_MAIN_VERSION, CHOLMOD_SUB_VERSION, CHOLMOD_SUBSUB_VERSION);
        d["eigen"] = dotted(EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION);
        d["compiler"] = std::string(__VERSION__);
        return d;
    }, "Versions the core was built against and the git commit it was built from (None outside a checkout)");
}
