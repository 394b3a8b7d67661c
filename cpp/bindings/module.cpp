// The private extension module eyelens._core. Each bind_*.cpp exposes one part of the core;
// the bindings only convert types, no numerics live here.
#include <pybind11/pybind11.h>

#include "errors.hpp"

namespace py = pybind11;

void bind_geometry(py::module_& m);
void bind_lens(py::module_& m);
void bind_eye(py::module_& m);
void bind_coupling(py::module_& m);
void bind_info(py::module_& m);

PYBIND11_MODULE(_core, m) {
    m.doc() = "eyelens C++ core: ocular surface, Maki-Ross lens, axisymmetric P2 eye, coupling";
    py::register_exception<eyelens::SolverFailure>(m, "SolverFailure", PyExc_RuntimeError);
    bind_geometry(m);
    bind_lens(m);
    bind_eye(m);
    bind_coupling(m);
    bind_info(m);
}
