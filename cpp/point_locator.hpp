// Point location on a P2 mesh: a quadtree over padded element bounding boxes, then a Newton
// inversion of the isoparametric map of each candidate element.
#pragma once
#include <cstdint>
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
    static constexpr double kMaxTol = 0.05;  // largest tol the box padding supports
    // How many elements locate(r, z) would try there (0 outside the tree): a measure of the
    // cost of location, for tests.
    int candidates(double r, double z) const;

private:
    // A node of the quadtree: a leaf lists the elements whose padded box meets it (ascending,
    // so that ties between elements are broken as a linear scan would); an inner node has four
    // children starting at `child`, ordered (r low, z low), (r high, z low), (r low, z high),
    // (r high, z high).
    struct Node {
        int child = -1;
        int begin = 0, end = 0;  // leaf: its range of items_
    };
    const P2Mesh& mesh_;
    const std::uint64_t id_;  // unique per locator (see locate)
    double r0_ = 0, z0_ = 0, r1_ = 0, z1_ = 0;  // the root's box
    std::vector<Node> nodes_;
    std::vector<int> items_;
    std::vector<double> diam_, bulge_;  // element diameters, bulges (see the .cpp)
    const Node* leaf(double r, double z) const;
    bool try_element(int e, double r, double z, double tol, Hit& hit, double& dist) const;
};

}  // namespace eyelens
