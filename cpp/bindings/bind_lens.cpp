// Bindings of the lens solver (cpp/lens.hpp). Surface holds raw pointers, so it is built here
// from Python-owned objects that outlive the call; the GIL is released only around the solve.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>

#include "lens.hpp"

namespace py = pybind11;
using namespace eyelens;

namespace {

py::array_t<double> as_array(const std::vector<double>& v) { return py::array_t<double>(v.size(), v.data()); }

Surface surface_of(const OcularSurface& base, const EvenSpline* delta) { return Surface{&base, delta}; }

}  // namespace

void bind_lens(py::module_& m) {
    py::enum_<LensIntegrator>(m, "LensIntegrator")
        .value("adams_fixed_point", LensIntegrator::AdamsFixedPoint)
        .value("adams_newton", LensIntegrator::AdamsNewton)
        .value("bdf_newton", LensIntegrator::BdfNewton);

    py::enum_<ShotEnd>(m, "ShotEnd")
        .value("reached", ShotEnd::Reached)
        .value("left_surface", ShotEnd::LeftSurface)
        .value("folded", ShotEnd::Folded);

    py::class_<LensOptions>(m, "LensOptions")
        .def(py::init([](double rtol, double atol, double r0, double sigma_lo, double sigma_hi, double shoot_tol, double residual_tol,
                         int max_shoot_iterations, int max_bracket_expansions, long max_steps,
                         double max_surface_slope, LensIntegrator integrator) {
                 LensOptions o;
                 o.rtol = rtol; o.atol = atol; o.r0 = r0; o.sigma_lo = sigma_lo; o.sigma_hi = sigma_hi;
                 o.shoot_tol = shoot_tol; o.residual_tol = residual_tol; o.max_shoot_iterations = max_shoot_iterations;
                 o.max_bracket_expansions = max_bracket_expansions; o.max_steps = max_steps;
                 o.max_surface_slope = max_surface_slope;
                 o.integrator = integrator;
                 return o;
             }),
             py::kw_only(), py::arg("rtol") = LensOptions{}.rtol, py::arg("atol") = LensOptions{}.atol,
             py::arg("r0") = LensOptions{}.r0, py::arg("sigma_lo") = LensOptions{}.sigma_lo,
             py::arg("sigma_hi") = LensOptions{}.sigma_hi, py::arg("shoot_tol") = LensOptions{}.shoot_tol,
             py::arg("residual_tol") = LensOptions{}.residual_tol,
             py::arg("max_shoot_iterations") = LensOptions{}.max_shoot_iterations,
             py::arg("max_bracket_expansions") = LensOptions{}.max_bracket_expansions,
             py::arg("max_steps") = LensOptions{}.max_steps,
             py::arg("max_surface_slope") = LensOptions{}.max_surface_slope,
             py::arg("integrator") = LensOptions{}.integrator)
        .def_readwrite("rtol", &LensOptions::rtol)
        .def_readwrite("atol", &LensOptions::atol)
        .def_readwrite("r0", &LensOptions::r0)
        .def_readwrite("sigma_lo", &LensOptions::sigma_lo)
        .def_readwrite("sigma_hi", &LensOptions::sigma_hi)
        .def_readwrite("shoot_tol", &LensOptions::shoot_tol)
        .def_readwrite("residual_tol", &LensOptions::residual_tol)
        .def_readwrite("max_shoot_iterations", &LensOptions::max_shoot_iterations)
        .def_readwrite("max_bracket_expansions", &LensOptions::max_bracket_expansions)
        .def_readwrite("max_steps", &LensOptions::max_steps)
        .def_readwrite("max_surface_slope", &LensOptions::max_surface_slope)
        .def_readwrite("integrator", &LensOptions::integrator);

    py::class_<LensSolution>(m, "LensSolution")
        .def_readonly("Sigma", &LensSolution::Sigma)
        .def_readonly("shoot_iterations", &LensSolution::shoot_iterations)
        .def_readonly("rhs_evaluations", &LensSolution::rhs_evaluations)
        .def_readonly("residual", &LensSolution::residual)
        .def_readonly("p0", &LensSolution::p0)
        .def_readonly("p_edge", &LensSolution::p_edge)
        .def_readonly("R_edge", &LensSolution::R_edge)
        .def_property_readonly("s", [](const LensSolution& x) { return as_array(x.s); })
        .def_property_readonly("R", [](const LensSolution& x) { return as_array(x.R); })
        .def_property_readonly("T", [](const LensSolution& x) { return as_array(x.T); })
        .def_property_readonly("eta_r", [](const LensSolution& x) { return as_array(x.eta_r); })
        .def_property_readonly("eta_z", [](const LensSolution& x) { return as_array(x.eta_z); })
        .def_property_readonly("eta_n", [](const LensSolution& x) { return as_array(x.eta_n); })
        .def_property_readonly("p", [](const LensSolution& x) { return as_array(x.p); })
        .def_property_readonly("p_fd", [](const LensSolution& x) { return as_array(x.p_fd); });

    py::class_<LensShot>(m, "LensShot")
        .def_readonly("end", &LensShot::end)
        .def_readonly("r_end", &LensShot::r_end)
        .def_readonly("F", &LensShot::F)
        .def_readonly("rhs_evaluations", &LensShot::rhs_evaluations)
        .def_readonly("steps", &LensShot::steps)
        .def_property_readonly("s", [](const LensShot& x) { return as_array(x.s); })
        .def_property_readonly("T", [](const LensShot& x) { return as_array(x.T); })
        .def_property_readonly("R", [](const LensShot& x) { return as_array(x.R); });

    m.def(
        "solve_lens",
        [](const OcularSurface& base, std::optional<const EvenSpline*> delta, const LensPosterior& g,
           const Thickness& tau, double E_lens, double sigma_lens, std::vector<double> grid,
           const LensOptions& opt) {
            const Surface H = surface_of(base, delta.value_or(nullptr));
            py::gil_scoped_release release;
            return solve_lens(H, g, tau, E_lens, sigma_lens, grid, opt);
        },
        py::arg("surface_base"), py::arg("delta"), py::arg("posterior"), py::arg("thickness"), py::arg("E_lens"),
        py::arg("sigma_lens"), py::arg("grid"), py::arg("options") = LensOptions{},
        "Shoot on Sigma and return the lens on `grid` (lengths cm, tau cm, E_lens and p MPa).");

    m.def(
        "shoot_lens",
        [](const OcularSurface& base, std::optional<const EvenSpline*> delta, const LensPosterior& g,
           const Thickness& tau, double sigma_lens, double Sigma, std::vector<double> grid, const LensOptions& opt) {
            const Surface H = surface_of(base, delta.value_or(nullptr));
            py::gil_scoped_release release;
            return shoot_lens(H, g, tau, sigma_lens, Sigma, grid, opt);
        },
        py::arg("surface_base"), py::arg("delta"), py::arg("posterior"), py::arg("thickness"), py::arg("sigma_lens"),
        py::arg("Sigma"), py::arg("grid") = std::vector<double>{}, py::arg("options") = LensOptions{},
        "One integration of the lens IVP at a given Sigma (no shooting).");
}
