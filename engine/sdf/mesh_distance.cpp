// Exact mesh distance (see mesh_distance.h). The walk visits the nearer child first, so the
// best distance shrinks early and prunes most of the tree.
#include "sdf/mesh_distance.h"

#include "core/error.h"

#include <array>
#include <cmath>
#include <limits>

namespace meldrt {
namespace {

double boxDistance2(const gpu::BvhNode& node, const glm::dvec3& p) {
    const glm::dvec3 d = glm::max(glm::max(glm::dvec3(node.lo) - p, p - glm::dvec3(node.hi)), glm::dvec3(0.0));
    return glm::dot(d, d);
}

} // namespace

glm::dvec3 closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const glm::dvec3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    const glm::dvec3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double denom = 1.0 / (va + vb + vc);
    return a + ab * (vb * denom) + ac * (vc * denom);
}

MeshDistance::MeshDistance(const Mesh& mesh) : bvh_(buildTriangleBvh(mesh)), winding_(mesh) {
    if (mesh.triangles.empty()) throw Error("mesh distance: the mesh has no triangles");
    corners_.reserve(bvh_.triangleOrder.size() * 3);
    for (uint32_t t : bvh_.triangleOrder)
        for (int k = 0; k < 3; ++k) corners_.push_back(glm::dvec3(mesh.positions[mesh.triangles[t][k]]));
}

double MeshDistance::closest(const glm::dvec3& p, glm::dvec3& closestPoint, uint32_t& triangle) const {
    double best2 = std::numeric_limits<double>::infinity();
    std::array<uint32_t, gpu::BVH_MAX_DEPTH + 2> stack{};
    uint32_t top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const gpu::BvhNode& node = bvh_.nodes[stack[--top]];
        if (boxDistance2(node, p) >= best2) continue;
        if (node.count > 0) {
            for (uint32_t k = 0; k < node.count; ++k) {
                const glm::dvec3* v = &corners_[3 * size_t(node.first + k)];
                const glm::dvec3 q = closestPointOnTriangle(p, v[0], v[1], v[2]);
                const double d2 = glm::dot(q - p, q - p);
                if (d2 < best2) {
                    best2 = d2;
                    closestPoint = q;
                    triangle = node.first + k;
                }
            }
            continue;
        }
        const double dl = boxDistance2(bvh_.nodes[node.first], p), dr = boxDistance2(bvh_.nodes[node.first + 1], p);
        // Far child first on the stack, so the near one is popped next.
        stack[top++] = dl < dr ? node.first + 1 : node.first;
        stack[top++] = dl < dr ? node.first : node.first + 1;
    }
    return std::sqrt(best2);
}

MeshDistance::Result MeshDistance::operator()(const glm::dvec3& p) const {
    glm::dvec3 q(0.0);
    uint32_t triangle = 0;
    const double d = closest(p, q, triangle);
    const bool inside = winding_(p) > 0.5;
    Result r;
    r.distance = inside ? -d : d;
    if (d > 1e-12) {
        r.normal = (p - q) / d * (inside ? -1.0 : 1.0);
    } else { // on the surface: the face normal
        const glm::dvec3* v = &corners_[3 * size_t(triangle)];
        const glm::dvec3 n = glm::cross(v[1] - v[0], v[2] - v[0]);
        if (glm::length(n) > 0.0) r.normal = glm::normalize(n);
    }
    return r;
}

} // namespace meldrt
