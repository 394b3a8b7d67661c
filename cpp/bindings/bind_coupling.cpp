#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "coupling.hpp"

namespace py = pybind11;
using namespace eyelens;

void bind_coupling(py::module_& m) {
    py::class_<CouplingOptions>(m, "CouplingOptions")
        .def(py::init([](double eps, int max_iterations, std::string relaxation, double omega,
                         double knot_spacing, double spline_x_max, double divergence_factor,
                         int anderson_depth, int max_step_halvings, double trust_fraction,
                         int tighten_after, double min_lens_rtol, int stall_iterations) {
                 return CouplingOptions{eps, max_iterations, std::move(relaxation), omega,
                                        knot_spacing, spline_x_max, divergence_factor,
                                        anderson_depth, max_step_halvings, trust_fraction,
                                        tighten_after, min_lens_rtol, stall_iterations};
             }),
             py::arg("eps") = 1e-6, py::arg("max_iterations") = 100, py::arg("relaxation") = "none",
             py::arg("omega") = 1.0, py::arg("knot_spacing") = 0.04, py::arg("spline_x_max") = 0.95,
             py::arg("divergence_factor") = 1e3, py::arg("anderson_depth") = 20,
             py::arg("max_step_halvings") = 12, py::arg("trust_fraction") = 0.25,
             py::arg("tighten_after") = 10, py::arg("min_lens_rtol") = 1e-13, py::arg("stall_iterations") = 25)
        .def_readwrite("eps", &CouplingOptions::eps)
        .def_readwrite("max_iterations", &CouplingOptions::max_iterations)
        .def_readwrite("relaxation", &CouplingOptions::relaxation)
        .def_readwrite("omega", &CouplingOptions::omega)
        .def_readwrite("knot_spacing", &CouplingOptions::knot_spacing)
        .def_readwrite("spline_x_max", &CouplingOptions::spline_x_max)
        .def_readwrite("divergence_factor", &CouplingOptions::divergence_factor)
        .def_readwrite("anderson_depth", &CouplingOptions::anderson_depth)
        .def_readwrite("max_step_halvings", &CouplingOptions::max_step_halvings)
        .def_readwrite("trust_fraction", &CouplingOptions::trust_fraction)
        .def_readwrite("tighten_after", &CouplingOptions::tighten_after)
        .def_readwrite("min_lens_rtol", &CouplingOptions::min_lens_rtol)
        .def_readwrite("stall_iterations", &CouplingOptions::stall_iterations);

    py::class_<CoupledSolution>(m, "CoupledSolution")
        .def_readonly("lens", &CoupledSolution::lens)
        .def_readonly("u", &CoupledSolution::u)
        .def_readonly("delta", &CoupledSolution::delta)
        .def_readonly("r_cut", &CoupledSolution::r_cut)
        .def_readonly("load_r", &CoupledSolution::load_r)
        .def_readonly("load_P", &CoupledSolution::load_P)
        .def_readonly("converged", &CoupledSolution::converged)
        .def_readonly("stop_reason", &CoupledSolution::stop_reason)
        .def_readonly("iterations", &CoupledSolution::iterations)
        .def_readonly("lens_rtol", &CoupledSolution::lens_rtol)
        .def_property_readonly("du", [](const CoupledSolution& s) { return s.history.du; })
        .def_property_readonly("dp", [](const CoupledSolution& s) { return s.history.dp; })
        .def_property_readonly("omega", [](const CoupledSolution& s) { return s.history.omega; })
        .def_property_readonly("halvings", [](const CoupledSolution& s) { return s.history.halvings; })
        .def_readonly("lens_seconds", &CoupledSolution::lens_seconds)
        .def_readonly("eye_seconds", &CoupledSolution::eye_seconds)
        .def_readonly("spline_seconds", &CoupledSolution::spline_seconds);

    m.def(
        "solve_coupled",
        [](const EyeSolver& eye, const OcularSurface& h, const LensPosterior& g, const Thickness& tau,
           double E_lens, double sigma_lens, const std::vector<double>& grid, const LensOptions& lens_opt,
           const CouplingOptions& opt, py::object progress) {
            CouplingProgress cb;
            if (!progress.is_none())
                cb = [progress](int n, double du, double dp) {
                    py::gil_scoped_acquire gil;
                    progress(n, du, dp);
                };
            py::gil_scoped_release release;
            return solve_coupled(eye, h, g, tau, E_lens, sigma_lens, grid, lens_opt, opt, cb);
        },
        py::arg("eye"), py::arg("h"), py::arg("g"), py::arg("tau"), py::arg("E_lens"),
        py::arg("sigma_lens"), py::arg("grid"), py::arg("lens_options"), py::arg("options"),
        py::arg("progress") = py::none(),
        "Staggered lens-eye fixed point; see cpp/coupling.hpp.");
}
