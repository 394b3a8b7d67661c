// Failures of a solver that has no trustworthy answer. The message says what went wrong;
// the bindings map this to eyelens._core.SolverFailure (a RuntimeError whose .kind is kind).
#pragma once
#include <stdexcept>
#include <string>
#include <utility>

namespace eyelens {

struct SolverFailure : std::runtime_error {
    // kind is a short machine-readable tag, e.g. "no_root", "surface_domain", "integration",
    // "mesh", "diverged", "factorization".
    SolverFailure(std::string kind_, const std::string& msg) : std::runtime_error(msg), kind(std::move(kind_)) {}
    std::string kind;
};

// Throws SolverFailure(kind, "kind: msg"): every message starts with its kind.
[[noreturn]] inline void fail(const std::string& kind, const std::string& msg) {
    throw SolverFailure(kind, kind + ": " + msg);
}

}  // namespace eyelens
