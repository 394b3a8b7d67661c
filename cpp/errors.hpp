// Failures of a solver that has no trustworthy answer. The message says what went wrong;
// the bindings map this to eyelens._core.SolverFailure (a RuntimeError).
#pragma once
#include <stdexcept>
#include <string>

namespace eyelens {

struct SolverFailure : std::runtime_error {
    // kind is a short machine-readable tag, e.g. "no_root", "surface_domain", "integration".
    SolverFailure(std::string kind_, const std::string& msg) : std::runtime_error(msg), kind(std::move(kind_)) {}
    std::string kind;
};

}  // namespace eyelens
