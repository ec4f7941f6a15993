// Exact signed distance to a triangle mesh: the closest point by a BVH walk (boxes pruned by
// their distance bound), the sign from the generalized winding number (winding_number.h), so
// it stays right on open meshes. Slow next to a grid lookup (microseconds per query); used for
// references, never per frame.
#pragma once

#include "accel/bvh.h"
#include "scene/mesh.h"
#include "sdf/winding_number.h"

#include <vector>

namespace meldrt {

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
glm::dvec3 closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c);

class MeshDistance {
public:
    struct Result {
        double distance = 0.0; // signed: negative inside (w > 0.5)
        glm::dvec3 normal{0.0, 1.0, 0.0}; // unit gradient of the signed distance at p
    };

    // Throws Error as buildTriangleBvh does; an empty mesh is an error too.
    explicit MeshDistance(const Mesh& mesh);

    // Unsigned distance and the closest point.
    double closest(const glm::dvec3& p, glm::dvec3& closestPoint, uint32_t& triangle) const;
    Result operator()(const glm::dvec3& p) const;

private:
    TriangleBvh bvh_;
    std::vector<glm::dvec3> corners_; // 3 per triangle, in BVH order
    WindingNumber winding_;
};

} // namespace meldrt
