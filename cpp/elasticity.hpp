// Axisymmetric linear elasticity on 6-node (P2, isoparametric) triangles in the (r, z) plane,
// r-weighted with the hoop terms (NOTES.md 6). Lengths in cm, E and pressures in MPa.
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <array>
#include <memory>
#include <vector>

namespace eyelens {

// Mesh as produced by eyelens.mesh: corner vertices first or not, no assumption.
struct P2Mesh {
    Eigen::MatrixX2d points;                        // (r, z) of every node
    std::vector<std::array<int, 6>> triangles;      // v0 v1 v2 m01 m12 m20, counter-clockwise
    std::vector<std::array<int, 3>> surface_edges;  // Gamma_out: (v0, v1, mid), ordered by r
    std::vector<int> axis_nodes;                    // Gamma_in,v: u_r = 0
    std::vector<int> bottom_nodes;                  // Gamma_in,h: u_z = 0
};

class EyeSolver {
public:
    EyeSolver(P2Mesh mesh, double nu);
    ~EyeSolver();

    // Quadrature points (r, z), element by element, where a modulus field is sampled.
    const Eigen::MatrixX2d& quadrature_points() const;
    // Homogeneous E: the matrix is E times a nu-only matrix, so this never refactorizes.
    void set_modulus(double E);
    // E at every quadrature point (same order as quadrature_points()); refactorizes.
    void set_modulus_field(const Eigen::VectorXd& E_qp);

    // Load of a normal pressure P(r) on Gamma_out, r the reference radius: P interpolated
    // linearly between samples (r_k, P_k), zero for r > r_cut; the edge containing r_cut is
    // split there so the jump is integrated exactly.
    Eigen::VectorXd pressure_load(const std::vector<double>& r, const std::vector<double>& P,
                                  double r_cut) const;
    // Nodal displacements (u_r, u_z), one row per mesh node. Factorizes on first use.
    Eigen::MatrixX2d solve(const Eigen::VectorXd& load);

    const P2Mesh& mesh() const;
    std::vector<int> surface_nodes() const;  // Gamma_out nodes sorted by r
    int n_dofs() const;                      // free unknowns after eliminating Dirichlet dofs
    double assembly_seconds() const;
    double factorization_seconds() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace eyelens
