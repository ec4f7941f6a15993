// Generalized winding number of a triangle soup (Jacobson et al. 2013): the signed solid angle
// that the surface subtends at a point, over 4 pi. It is 1 inside and 0 outside a closed,
// outward-oriented mesh and degrades gracefully (a value near 0.5 around a hole) for open
// shells, overlapping parts and self-intersections, so "w > 0.5" is an inside test that holes
// do not break.
//
// WindingNumber evaluates it fast in the manner of Barill et al. 2018: a BVH over the
// triangles stores per node the area-weighted normal sum (dipole) and its first and second
// moments about the node's area centroid; nodes farther than beta times their radius use that
// second-order expansion, the rest sum exact solid angles.
#pragma once

#include "accel/bvh.h"
#include "scene/mesh.h"

#include <array>
#include <cstdint>
#include <vector>

namespace meldrt {

inline constexpr double kDefaultWindingBeta = 2.0;

// Signed solid angle of triangle (a, b, c) seen from p, in [-2 pi, 2 pi]: positive where p lies
// behind the triangle (on the side opposite its normal (b - a) x (c - a)). Van Oosterom and
// Strackee's formula; 0 for p on the triangle's plane and for degenerate triangles.
double triangleSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& p);

// Sum over every triangle: O(triangles) per point. The reference the fast version is tested against.
double exactWindingNumber(const Mesh& mesh, const glm::dvec3& p);

class WindingNumber {
public:
    // Throws Error as buildTriangleBvh does (bad indices, non-finite positions), or for beta <= 1
    // (the expansion does not converge for points inside a node's bounding sphere).
    explicit WindingNumber(const Mesh& mesh, double beta = kDefaultWindingBeta);

    double operator()(const glm::dvec3& p) const;

    // Immutable after construction, so one object may be evaluated from many threads.
    size_t nodeCount() const { return nodes_.size(); }

private:
    struct Node {
        glm::dvec3 centre{0.0};   // area-weighted centroid of the node's triangles
        double radius = 0.0;      // every vertex of the node lies within this of centre
        double area = 0.0;        // total triangle area
        glm::dvec3 normalSum{0.0}; // sum of area * unit normal (half the cross products)
        glm::dmat3 moment{0.0};   // column j, row k: integral of d_k n_j dA, d = x - centre
        std::array<glm::dmat3, 3> second{glm::dmat3(0.0), glm::dmat3(0.0), glm::dmat3(0.0)}; // [j] row k col l: d_k d_l n_j
        uint32_t first = 0, count = 0; // as gpu::BvhNode: children at first, first + 1 when count == 0
    };

    void buildLeaf(Node& node, const gpu::BvhNode& src);
    void mergeChildren(Node& node);
    double farField(const Node& node, const glm::dvec3& p) const;

    std::vector<Node> nodes_;
    std::vector<glm::dvec3> corners_; // 3 per triangle, in BVH order
    double beta_;
};

} // namespace meldrt
