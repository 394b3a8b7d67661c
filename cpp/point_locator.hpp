// Point location on a P2 mesh: a uniform bucket grid over element bounding boxes, then a
// Newton inversion of the isoparametric map of each candidate element.
#pragma once
#include <vector>

#include "p2_mesh.hpp"

namespace eyelens {

class PointLocator {
public:
    // Keeps a reference to mesh, which must outlive the locator.
    explicit PointLocator(const P2Mesh& mesh);

    struct Hit {
        int element = -1;       // -1: not found
        double xi = 0, eta = 0; // reference coordinates, inside the reference triangle
    };
    // A point is accepted if it lies within tol * (element diameter) of an element: the
    // curved boundary of the mesh and the true boundary differ by the geometric error of the
    // P2 edges, so points on the true boundary may sit just outside. The returned reference
    // point is the nearest point of the reference triangle (no extrapolation).
    Hit locate(double r, double z, double tol = 1e-6) const;
    static constexpr double kMaxTol = 0.05;  // largest tol the bucket padding supports

private:
    const P2Mesh& mesh_;
    double r0_ = 0, z0_ = 0, cell_ = 1;
    int nr_ = 1, nz_ = 1;
    std::vector<int> start_, items_;    // CSR lists of elements per cell
    std::vector<double> diam_;          // element diameters
    bool try_element(int e, double r, double z, double tol, Hit& hit, double& dist) const;
};

}  // namespace eyelens
