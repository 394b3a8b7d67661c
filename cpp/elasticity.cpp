// EyeSolver as an object: construction, views at other moduli (copy-on-write of the
// System), the modulus and the accessors. The work is done in elasticity_mesh.cpp (checks,
// quadrature, boundary, dofs), elasticity_assembly.cpp (matrix, strains), elasticity_solve.cpp
// (factorization, solves) and elasticity_load.cpp (pressure loads).
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "elasticity_impl.hpp"
#include "format.hpp"

namespace eyelens {

Lame lame(double E, double nu) {
    return {E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))};
}

EyeSolver::EyeSolver(P2Mesh mesh, double nu, int quadrature_degree) {
    if (!(nu >= 0 && nu < 0.5)) throw std::invalid_argument("nu = " + format_number(nu) + ": allowed range is [0, 0.5)");
    auto impl = std::make_shared<Impl>();
    impl->mesh = std::move(mesh);
    impl->nu = nu;
    impl->rule = &triangle_rule(quadrature_degree);
    impl->validate();
    impl->build_quadrature();
    impl->build_boundary();
    impl->build_dofs();
    sys_ = std::make_shared<System>();
    sys_->assemble(*impl, nullptr);
    impl_ = std::move(impl);
}

EyeSolver::EyeSolver(std::shared_ptr<const Impl> impl, std::shared_ptr<System> sys, double E)
    : impl_(std::move(impl)), sys_(std::move(sys)), E_(E) {}

EyeSolver::~EyeSolver() = default;

namespace {
void check_modulus(double E) {
    if (!(std::isfinite(E) && E > 0)) throw std::invalid_argument("E = " + format_number(E) + ": must be finite and > 0");
}
}  // namespace

std::unique_ptr<EyeSolver> EyeSolver::at_modulus(double E) const {
    check_modulus(E);
    if (!sys_->homogeneous) throw std::logic_error("at_modulus(): a modulus field is set");
    return std::unique_ptr<EyeSolver>(new EyeSolver(impl_, sys_, E));
}

// use_count() is exact here: only this solver's own calls copy sys_ (at_modulus), and the
// mutators that call this must not run concurrently with them.
EyeSolver::System& EyeSolver::own_system() {
    if (sys_.use_count() > 1) sys_ = sys_->unfactorized_copy();
    return *sys_;
}

const Eigen::MatrixX2d& EyeSolver::quadrature_points() const { return impl_->qx; }
const Eigen::VectorXd& EyeSolver::quadrature_weights() const { return impl_->qw; }
int EyeSolver::points_per_element() const { return static_cast<int>(impl_->ref.size()); }
int EyeSolver::quadrature_degree() const { return impl_->rule->degree; }
double EyeSolver::nu() const { return impl_->nu; }
bool EyeSolver::homogeneous() const { return sys_->homogeneous; }

void EyeSolver::set_modulus(double E) {
    check_modulus(E);
    if (!sys_->homogeneous) {  // back from a field: the unit-E matrix is needed again
        System& sys = own_system();
        sys.homogeneous = true;
        sys.E_qp.resize(0);
        sys.assemble(*impl_, nullptr);
    }
    E_ = E;
}

void EyeSolver::set_modulus_field(const Eigen::VectorXd& E_qp) {
    if (E_qp.size() != impl_->qx.rows())
        throw std::invalid_argument("E_qp: has " + std::to_string(E_qp.size()) + " values, expected one per "
                                    "quadrature point (" + std::to_string(impl_->qx.rows()) + ")");
    for (Eigen::Index k = 0; k < E_qp.size(); ++k)
        if (!(std::isfinite(E_qp(k)) && E_qp(k) > 0))
            throw std::invalid_argument("E_qp[" + std::to_string(k) + "] = " + format_number(E_qp(k)) +
                                        ": must be finite and > 0");
    System& sys = own_system();
    sys.homogeneous = false;
    sys.E_qp = E_qp;
    sys.assemble(*impl_, &sys.E_qp);
    std::lock_guard<std::mutex> lock(sys.mutex);
    sys.factorize();
}

double EyeSolver::modulus() const {
    if (!sys_->homogeneous) throw std::logic_error("modulus(): a modulus field is set; use modulus_at_quadrature()");
    return E_;
}

Eigen::VectorXd EyeSolver::modulus_at_quadrature() const {
    if (sys_->homogeneous) return Eigen::VectorXd::Constant(impl_->qx.rows(), E_);
    return sys_->E_qp;
}

Eigen::SparseMatrix<double> EyeSolver::assembled_matrix() const {
    if (sys_->homogeneous) return E_ * sys_->K;
    return sys_->K;
}
const std::vector<int>& EyeSolver::free_dofs() const { return impl_->free_dofs; }
const P2Mesh& EyeSolver::mesh() const { return impl_->mesh; }

std::vector<int> EyeSolver::surface_nodes() const {
    std::vector<int> nodes;
    for (const auto& ed : impl_->mesh.surface_edges) nodes.insert(nodes.end(), ed.begin(), ed.end());
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    const auto& x = impl_->mesh.points;
    // Ties in r (none on a graph z = h(r)) fall back to descending z, i.e. along the surface.
    std::sort(nodes.begin(), nodes.end(), [&](int a, int b) {
        return x(a, 0) != x(b, 0) ? x(a, 0) < x(b, 0) : x(a, 1) > x(b, 1);
    });
    return nodes;
}

int EyeSolver::n_dofs() const { return static_cast<int>(impl_->free_dofs.size()); }
double EyeSolver::assembly_seconds() const { return sys_->t_assembly; }
double EyeSolver::analysis_seconds() const {
    std::lock_guard<std::mutex> lock(sys_->mutex);  // a first solve may be factorizing
    return sys_->t_analyze;
}
double EyeSolver::factorization_seconds() const {
    std::lock_guard<std::mutex> lock(sys_->mutex);
    return sys_->t_factor;
}
double EyeSolver::solve_seconds() const { return t_solve_; }

const PointLocator& EyeSolver::locator() const {
    std::call_once(impl_->locator_once, [&] { impl_->loc = std::make_unique<PointLocator>(impl_->mesh); });
    return *impl_->loc;
}
}  // namespace eyelens
