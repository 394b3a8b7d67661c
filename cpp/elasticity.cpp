// Assembly and solution of the r-weighted axisymmetric elasticity problem (NOTES.md 6):
//   int [lambda div u div w + 2 mu (eps_rr eps_rr + eps_zz eps_zz + eps_tt eps_tt
//        + 2 eps_rz eps_rz)] r dr dz = -int_Gamma_out P (w.n) r ds.
#include "elasticity.hpp"

#include <Eigen/CholmodSupport>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "errors.hpp"
#include "format.hpp"
#include "p2_element.hpp"
#include "point_locator.hpp"
#include "quadrature.hpp"
#include "timing.hpp"

namespace eyelens {

Lame lame(double E, double nu) {
    return {E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))};
}

namespace {

using Mat4 = Eigen::Matrix4d;
using B4x12 = Eigen::Matrix<double, 4, 12>;
using Mat12 = Eigen::Matrix<double, 12, 12>;

// D for the strain vector (eps_rr, eps_zz, eps_tt, gamma_rz).
Mat4 elasticity_D(double E, double nu) {
    const Lame L = lame(E, nu);
    Mat4 D = Mat4::Zero();
    D.topLeftCorner<3, 3>().setConstant(L.lambda);
    for (int i = 0; i < 3; ++i) D(i, i) += 2 * L.mu;
    D(3, 3) = L.mu;
    return D;
}

// Strain-displacement matrix at a point with radius r > 0; columns are node-interleaved dofs.
B4x12 strain_matrix(const p2::Shape& s, const p2::Mapped& m) {
    B4x12 B = B4x12::Zero();
    const double r = m.x(0);
    for (int i = 0; i < 6; ++i) {
        B(0, 2 * i) = m.dNdx(i, 0);
        B(1, 2 * i + 1) = m.dNdx(i, 1);
        B(2, 2 * i) = s.N(i) / r;
        B(3, 2 * i) = m.dNdx(i, 1);
        B(3, 2 * i + 1) = m.dNdx(i, 0);
    }
    return B;
}

std::uint64_t edge_key(int a, int b) {
    if (a > b) std::swap(a, b);
    return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
}

// Piecewise-linear P(r): constant beyond the samples.
struct PressureProfile {
    const std::vector<double>& r;
    const std::vector<double>& P;
    // Index k of the linear piece [r_k, r_{k+1}] that contains x (-1 below, n-1 above).
    int piece(double x) const {
        return static_cast<int>(std::upper_bound(r.begin(), r.end(), x) - r.begin()) - 1;
    }
    double eval_on(int k, double x) const {
        const int n = static_cast<int>(r.size());
        if (k < 0) return P.front();
        if (k >= n - 1) return P.back();
        return P[k] + (P[k + 1] - P[k]) * (x - r[k]) / (r[k + 1] - r[k]);
    }
};

// Roots in (0, 1) of a t^2 + b t + c = 0.
void roots_in_unit(double a, double b, double c, std::vector<double>& out) {
    const double eps = 1e-13;
    auto keep = [&](double t) { if (t > eps && t < 1 - eps) out.push_back(t); };
    const double scale = std::fabs(a) + std::fabs(b) + std::fabs(c);
    if (scale == 0) return;
    if (std::fabs(a) <= 1e-14 * scale) {
        if (b != 0) keep(-c / b);
        return;
    }
    const double disc = b * b - 4 * a * c;
    if (disc < 0) return;
    const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    keep(q / a);
    if (q != 0) keep(c / q);
}

}  // namespace

struct EyeSolver::Impl {
    P2Mesh mesh;
    double nu = 0;
    const TriangleRule* rule = nullptr;
    std::vector<p2::Shape> ref;        // shape functions at the rule's points
    Eigen::MatrixX2d qx;               // quadrature points
    Eigen::VectorXd qw;                // w * detJ * r
    std::vector<int> free_index;       // global dof -> row, or -1 for a Dirichlet dof
    std::vector<int> free_dofs;
    std::vector<std::array<int, 3>> surface;  // Gamma_out edges oriented as in their triangle
    std::unordered_map<std::uint64_t, std::array<int, 2>> boundary;  // edge -> (triangle, local edge)

    // Built on first use by whichever thread asks first.
    mutable std::once_flag locator_once;
    mutable std::unique_ptr<PointLocator> loc;

    p2::Nodes nodes(int e) const { return element_nodes(mesh, e); }
    int dof(int e, int a) const { return 2 * mesh.triangles[e][a / 2] + a % 2; }

    void validate();
    void build_quadrature();
    void build_boundary();
    void build_dofs();
    std::array<int, 3> oriented_boundary_edge(const std::array<int, 3>& edge, const char* what) const;
};

struct EyeSolver::System {
    Eigen::SparseMatrix<double> K;     // unit-E matrix (homogeneous) or the field's matrix
    bool homogeneous = true;
    Eigen::VectorXd E_qp;
    double t_assembly = 0;
    // The factorization, its lazy first computation and its timings: guarded by mutex, because
    // Eigen's solve() hands CHOLMOD the one cholmod_common that llt owns, and CHOLMOD writes it
    // (status, memory counters, workspace) on every call: it is not safe for concurrent calls.
    std::mutex mutex;
    Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt;
    bool analyzed = false, factorized = false;
    double t_analyze = 0, t_factor = 0;

    void assemble(const Impl& geo, const Eigen::VectorXd* field);
    void factorize();  // caller holds mutex
    void factorize_once();
    Eigen::VectorXd triangular_solves(const Eigen::VectorXd& f);
    // The same matrix with no factorization (a solver about to change its own matrix).
    std::shared_ptr<System> unfactorized_copy() const;
};

void EyeSolver::Impl::validate() {
    const Eigen::Index N = mesh.points.rows();
    if (N < 3) throw std::invalid_argument("mesh.points: need at least 3 nodes, got " + std::to_string(N));
    if (!mesh.points.allFinite()) throw std::invalid_argument("mesh.points: must be finite");
    const double scale = (mesh.points.colwise().maxCoeff() - mesh.points.colwise().minCoeff()).norm();
    if (mesh.points.col(0).minCoeff() < -1e-12 * scale)
        throw std::invalid_argument("mesh.points: r must be >= 0 (the meridian half-plane), min r = " +
                                    format_number(mesh.points.col(0).minCoeff()));
    if (mesh.triangles.empty()) throw std::invalid_argument("mesh.triangles: empty");
    std::vector<char> used(N, 0);
    for (size_t e = 0; e < mesh.triangles.size(); ++e) {
        const auto& t = mesh.triangles[e];
        for (int i = 0; i < 6; ++i) {
            if (t[i] < 0 || t[i] >= N)
                throw std::invalid_argument("mesh.triangles[" + std::to_string(e) + "]: node index " +
                                            std::to_string(t[i]) + " not in [0, " + std::to_string(N) + ")");
            for (int j = 0; j < i; ++j)
                if (t[j] == t[i])
                    throw std::invalid_argument("mesh.triangles[" + std::to_string(e) + "]: repeated node " +
                                                std::to_string(t[i]));
            used[t[i]] = 1;
        }
    }
    for (Eigen::Index k = 0; k < N; ++k)
        if (!used[k])
            throw std::invalid_argument("mesh.points[" + std::to_string(k) +
                                        "] belongs to no triangle (compact the node set)");
    auto check_nodes = [&](const std::vector<int>& v, const char* name) {
        for (int k : v)
            if (k < 0 || k >= N)
                throw std::invalid_argument(std::string(name) + ": node index " + std::to_string(k) +
                                            " not in [0, " + std::to_string(N) + ")");
    };
    check_nodes(mesh.axis_nodes, "mesh.axis_nodes");
    check_nodes(mesh.bottom_nodes, "mesh.bottom_nodes");
    for (const auto& ed : mesh.surface_edges)
        check_nodes({ed[0], ed[1], ed[2]}, "mesh.surface_edges");
    // Without a u_z condition the axial translation is a zero-energy mode.
    if (mesh.bottom_nodes.empty())
        throw std::invalid_argument("mesh.bottom_nodes: empty; u_z = 0 must hold somewhere");
}

void EyeSolver::Impl::build_quadrature() {
    const int M = static_cast<int>(mesh.triangles.size());
    const int nq = static_cast<int>(rule->w.size());
    ref.clear();
    for (const auto& p : rule->xi) ref.push_back(p2::shape(p[0], p[1]));
    qx.resize(static_cast<Eigen::Index>(M) * nq, 2);
    qw.resize(static_cast<Eigen::Index>(M) * nq);
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = nodes(e);
        for (int q = 0; q < nq; ++q) {
            const p2::Mapped m = p2::map(X, ref[q]);
            if (!(m.detJ > 0))
                throw std::invalid_argument("mesh.triangles[" + std::to_string(e) +
                                            "]: clockwise or inverted element (det J = " + format_number(m.detJ) +
                                            " at a quadrature point)");
            if (!(m.x(0) > 0))
                throw std::invalid_argument("mesh.triangles[" + std::to_string(e) +
                                            "]: a quadrature point has r <= 0 (element crosses the axis)");
            const Eigen::Index k = static_cast<Eigen::Index>(e) * nq + q;
            qx.row(k) = m.x.transpose();
            qw(k) = rule->w[q] * m.detJ * m.x(0);
        }
    }
}

void EyeSolver::Impl::build_boundary() {
    std::unordered_map<std::uint64_t, std::array<int, 3>> seen;  // key -> (triangle, local, count)
    for (size_t e = 0; e < mesh.triangles.size(); ++e)
        for (int l = 0; l < 3; ++l) {
            const auto& t = mesh.triangles[e];
            auto [it, fresh] = seen.try_emplace(edge_key(t[p2::kEdges[l][0]], t[p2::kEdges[l][1]]),
                                                std::array<int, 3>{static_cast<int>(e), l, 0});
            ++it->second[2];
            (void)fresh;
        }
    for (const auto& [key, v] : seen)
        if (v[2] == 1) boundary.emplace(key, std::array<int, 2>{v[0], v[1]});
    surface.clear();
    for (const auto& ed : mesh.surface_edges) surface.push_back(oriented_boundary_edge(ed, "mesh.surface_edges"));
}

std::array<int, 3> EyeSolver::Impl::oriented_boundary_edge(const std::array<int, 3>& ed, const char* what) const {
    auto it = boundary.find(edge_key(ed[0], ed[1]));
    if (it == boundary.end())
        throw std::invalid_argument(std::string(what) + ": (" + std::to_string(ed[0]) + ", " + std::to_string(ed[1]) +
                                    ") is not a boundary edge of the mesh");
    const auto& t = mesh.triangles[it->second[0]];
    const int* le = p2::kEdges[it->second[1]];
    if (t[le[2]] != ed[2])
        throw std::invalid_argument(std::string(what) + ": mid node " + std::to_string(ed[2]) + " of edge (" +
                                    std::to_string(ed[0]) + ", " + std::to_string(ed[1]) +
                                    ") differs from its triangle's mid node " + std::to_string(t[le[2]]));
    // The triangle is counter-clockwise, so its own direction puts the domain on the left.
    return {t[le[0]], t[le[1]], t[le[2]]};
}

void EyeSolver::Impl::build_dofs() {
    const int n = 2 * static_cast<int>(mesh.points.rows());
    std::vector<char> fixed(n, 0);
    for (int k : mesh.axis_nodes) fixed[2 * k] = 1;
    for (int k : mesh.bottom_nodes) fixed[2 * k + 1] = 1;
    free_index.assign(n, -1);
    free_dofs.clear();
    for (int d = 0; d < n; ++d)
        if (!fixed[d]) {
            free_index[d] = static_cast<int>(free_dofs.size());
            free_dofs.push_back(d);
        }
    if (free_dofs.empty()) throw std::invalid_argument("mesh: every dof is fixed");
}

// Element matrices summed into K; E at the quadrature points from field, or 1.
void EyeSolver::System::assemble(const Impl& geo, const Eigen::VectorXd* field) {
    const auto t0 = Clock::now();
    const int M = static_cast<int>(geo.mesh.triangles.size());
    const int nq = static_cast<int>(geo.ref.size());
    const Mat4 D1 = elasticity_D(1.0, geo.nu);
    const bool first = K.nonZeros() == 0;
    std::vector<Eigen::Triplet<double>> trip;
    if (first) trip.reserve(static_cast<size_t>(M) * 144);
    else std::fill(K.valuePtr(), K.valuePtr() + K.nonZeros(), 0.0);
    Mat12 Ke;
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = geo.nodes(e);
        Ke.setZero();
        for (int q = 0; q < nq; ++q) {
            const p2::Mapped m = p2::map(X, geo.ref[q]);
            const B4x12 B = strain_matrix(geo.ref[q], m);
            const double Eq = field ? (*field)(static_cast<Eigen::Index>(e) * nq + q) : 1.0;
            Ke.noalias() += (geo.rule->w[q] * m.detJ * m.x(0) * Eq) * (B.transpose() * (D1 * B));
        }
        for (int a = 0; a < 12; ++a) {
            const int ga = geo.free_index[geo.dof(e, a)];
            if (ga < 0) continue;
            for (int b = 0; b < 12; ++b) {
                const int gb = geo.free_index[geo.dof(e, b)];
                if (gb < 0) continue;
                if (first) trip.emplace_back(ga, gb, Ke(a, b));
                else K.coeffRef(ga, gb) += Ke(a, b);
            }
        }
    }
    if (first) {
        const int n = static_cast<int>(geo.free_dofs.size());
        K.resize(n, n);
        K.setFromTriplets(trip.begin(), trip.end());
        K.makeCompressed();
    }
    factorized = false;
    t_assembly = seconds_since(t0);
}

void EyeSolver::System::factorize() {
    const auto t0 = Clock::now();
    llt.cholmod().print = 0;  // CHOLMOD reports failures through info(), we throw below
    if (!analyzed) {
        llt.analyzePattern(K);
        analyzed = true;
        t_analyze = seconds_since(t0);
    }
    const auto t1 = Clock::now();
    llt.factorize(K);
    if (llt.info() != Eigen::Success)
        fail("factorization",
             "the stiffness matrix is not positive definite (CHOLMOD failed); check the Dirichlet nodes and the modulus");
    factorized = true;
    t_factor = seconds_since(t1);
}

void EyeSolver::System::factorize_once() {
    std::lock_guard<std::mutex> lock(mutex);
    if (!factorized) factorize();
}

Eigen::VectorXd EyeSolver::System::triangular_solves(const Eigen::VectorXd& f) {
    std::lock_guard<std::mutex> lock(mutex);
    Eigen::VectorXd x = llt.solve(f);
    if (llt.info() != Eigen::Success || !x.allFinite())
        fail("solve", "CHOLMOD triangular solves failed");
    return x;
}

std::shared_ptr<EyeSolver::System> EyeSolver::System::unfactorized_copy() const {
    auto s = std::make_shared<System>();
    s->K = K;  // keeps the pattern, so a reassembly sums into it exactly as here
    s->homogeneous = homogeneous;
    s->E_qp = E_qp;
    s->t_assembly = t_assembly;
    return s;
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

Eigen::VectorXd EyeSolver::pressure_load(const std::vector<double>& r, const std::vector<double>& P,
                                         double r_cut) const {
    return boundary_pressure_load(impl_->mesh.surface_edges, r, P, r_cut);
}

Eigen::VectorXd EyeSolver::boundary_pressure_load(const std::vector<std::array<int, 3>>& edges,
                                                  const std::vector<double>& r, const std::vector<double>& P,
                                                  double r_cut) const {
    if (r.empty() || r.size() != P.size())
        throw std::invalid_argument("pressure samples: r and P must be non-empty and of equal length (got " +
                                    std::to_string(r.size()) + " and " + std::to_string(P.size()) + ")");
    for (size_t k = 0; k < r.size(); ++k) {
        if (!std::isfinite(r[k]) || !std::isfinite(P[k]))
            throw std::invalid_argument("pressure samples: r[" + std::to_string(k) + "], P[" + std::to_string(k) +
                                        "] must be finite");
        if (k > 0 && !(r[k] > r[k - 1]))
            throw std::invalid_argument("pressure samples: r must be strictly increasing (r[" + std::to_string(k) +
                                        "] = " + format_number(r[k]) + ")");
    }
    if (std::isnan(r_cut)) throw std::invalid_argument("r_cut: must not be NaN");
    const PressureProfile prof{r, P};
    static const LineRule gauss = gauss_legendre(4);  // P r N (n ds) has degree 7 in t on a piece
    const Eigen::MatrixX2d& x = impl_->mesh.points;
    Eigen::VectorXd f = Eigen::VectorXd::Zero(2 * x.rows());
    std::vector<double> cuts;
    for (const auto& given : edges) {
        const auto ed = impl_->oriented_boundary_edge(given, "load edges");
        const Eigen::Vector2d xa = x.row(ed[0]), xb = x.row(ed[1]), xm = x.row(ed[2]);
        // x(t) = xa N_a + xb N_b + xm N_m = A t^2 + B t + xa.
        const Eigen::Vector2d A = 2 * xa + 2 * xb - 4 * xm, B = -3 * xa - xb + 4 * xm;
        double rlo = std::min(xa(0), xb(0)), rhi = std::max(xa(0), xb(0));
        if (A(0) != 0) {
            const double tv = -B(0) / (2 * A(0));
            if (tv > 0 && tv < 1) {
                const double rv = (A(0) * tv + B(0)) * tv + xa(0);
                rlo = std::min(rlo, rv);
                rhi = std::max(rhi, rv);
            }
        }
        if (rlo > r_cut) continue;  // entirely unloaded
        cuts.assign({0.0, 1.0});
        if (std::isfinite(r_cut)) roots_in_unit(A(0), B(0), xa(0) - r_cut, cuts);
        for (auto k = std::upper_bound(r.begin(), r.end(), rlo); k != r.end() && *k < rhi; ++k)
            roots_in_unit(A(0), B(0), xa(0) - *k, cuts);
        std::sort(cuts.begin(), cuts.end());
        for (size_t p = 0; p + 1 < cuts.size(); ++p) {
            const double ta = cuts[p], tb = cuts[p + 1];
            if (tb - ta <= 0) continue;
            const double tm = 0.5 * (ta + tb), rm = (A(0) * tm + B(0)) * tm + xa(0);
            if (rm > r_cut) continue;
            const int piece = prof.piece(rm);  // no sample inside (ta, tb): one linear piece
            for (size_t g = 0; g < gauss.t.size(); ++g) {
                const double t = ta + (tb - ta) * gauss.t[g], wt = (tb - ta) * gauss.w[g];
                const Eigen::Vector2d xt = (A * t + B) * t + xa, dx = 2 * A * t + B;
                const double Pt = prof.eval_on(piece, xt(0));
                // Outward n ds = (dz, -dr) dt for the triangle's counter-clockwise direction.
                const Eigen::Vector2d nds(dx(1), -dx(0));
                const double Nt[3] = {(1 - t) * (1 - 2 * t), t * (2 * t - 1), 4 * t * (1 - t)};
                const double c = -Pt * xt(0) * wt;
                for (int i = 0; i < 3; ++i) {
                    f(2 * ed[i]) += c * Nt[i] * nds(0);
                    f(2 * ed[i] + 1) += c * Nt[i] * nds(1);
                }
            }
        }
    }
    return f;
}

Eigen::MatrixX2d EyeSolver::solve(const Eigen::VectorXd& load) const {
    const Eigen::Index N = impl_->mesh.points.rows();
    if (load.size() != 2 * N)
        throw std::invalid_argument("load: has " + std::to_string(load.size()) + " entries, expected 2 N = " +
                                    std::to_string(2 * N));
    if (!load.allFinite()) throw std::invalid_argument("load: must be finite");
    sys_->factorize_once();
    const auto t0 = Clock::now();
    const auto& fd = impl_->free_dofs;
    Eigen::VectorXd f(fd.size());
    for (size_t i = 0; i < fd.size(); ++i) f(i) = load(fd[i]);
    Eigen::VectorXd x = sys_->triangular_solves(f);
    if (sys_->homogeneous) x /= E_;
    Eigen::MatrixX2d u = Eigen::MatrixX2d::Zero(N, 2);
    for (size_t i = 0; i < fd.size(); ++i) u(fd[i] / 2, fd[i] % 2) = x(i);
    t_solve_ = seconds_since(t0);
    return u;
}

Eigen::MatrixXd EyeSolver::strains_at_quadrature(const Eigen::MatrixX2d& u) const {
    const Eigen::Index N = impl_->mesh.points.rows();
    if (u.rows() != N) throw std::invalid_argument("u: expected " + std::to_string(N) + " rows (one per node)");
    const int M = static_cast<int>(impl_->mesh.triangles.size()), nq = points_per_element();
    Eigen::MatrixXd eps(static_cast<Eigen::Index>(M) * nq, 4);
    for (int e = 0; e < M; ++e) {
        const p2::Nodes X = impl_->nodes(e);
        Eigen::Matrix<double, 6, 2> ue;
        for (int i = 0; i < 6; ++i) ue.row(i) = u.row(impl_->mesh.triangles[e][i]);
        for (int q = 0; q < nq; ++q) {
            const p2::Mapped m = p2::map(X, impl_->ref[q]);
            const Eigen::Matrix2d G = ue.transpose() * m.dNdx;  // G(i, j) = d u_i / d x_j
            const double ur = impl_->ref[q].N.dot(ue.col(0));
            eps.row(static_cast<Eigen::Index>(e) * nq + q) << G(0, 0), G(1, 1), ur / m.x(0), G(0, 1) + G(1, 0);
        }
    }
    return eps;
}

Eigen::MatrixXd EyeSolver::interpolate_at_quadrature(const Eigen::MatrixXd& nodal) const {
    const Eigen::Index N = impl_->mesh.points.rows();
    if (nodal.rows() != N) throw std::invalid_argument("nodal: expected " + std::to_string(N) + " rows (one per node)");
    const int M = static_cast<int>(impl_->mesh.triangles.size()), nq = points_per_element();
    Eigen::MatrixXd out(static_cast<Eigen::Index>(M) * nq, nodal.cols());
    Eigen::MatrixXd fe(6, nodal.cols());
    for (int e = 0; e < M; ++e) {
        for (int i = 0; i < 6; ++i) fe.row(i) = nodal.row(impl_->mesh.triangles[e][i]);
        for (int q = 0; q < nq; ++q)
            out.row(static_cast<Eigen::Index>(e) * nq + q) = impl_->ref[q].N.transpose() * fe;
    }
    return out;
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
