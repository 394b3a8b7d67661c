// Apply a scalar Jet-valued function elementwise to a numpy array -> (v, d1, d2) arrays.
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <tuple>

#include "surface.hpp"

namespace eyelens_bind {
namespace py = pybind11;
using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;

template <class F>
std::tuple<Arr, Arr, Arr> jet_map(const Arr& x, F&& f) {
    auto in = x.unchecked();
    Arr v(x.request().shape), d1(x.request().shape), d2(x.request().shape);
    double *pv = v.mutable_data(), *p1 = d1.mutable_data(), *p2 = d2.mutable_data();
    const double* px = x.data();
    (void)in;
    for (py::ssize_t i = 0; i < x.size(); ++i) {
        const eyelens::Jet j = f(px[i]);
        pv[i] = j.v; p1[i] = j.d1; p2[i] = j.d2;
    }
    return {v, d1, d2};
}
}  // namespace eyelens_bind
