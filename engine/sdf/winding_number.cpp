// Generalized winding number, exact and hierarchical (see winding_number.h).
//
// Far field: a node's triangles contribute (1/4pi) sum_i integral over triangle i of
// g(x - p) . n_i dA with g = grad phi, phi(r) = -1/|r|. Taylor expansion about the node centre c
// (r = c - p, x = c + d) to second order:
//   N_j phi_j + M_kj phi_kj + 1/2 T_klj phi_klj,
// with N = integral of n, M_kj = integral of d_k n_j, T_klj = integral of d_k d_l n_j over the
// node's triangles and phi_j = r_j / |r|^3, phi_kj = delta_kj / |r|^3 - 3 r_k r_j / |r|^5,
// phi_klj = -3 (delta_kl r_j + delta_kj r_l + delta_lj r_k) / |r|^5 + 15 r_k r_l r_j / |r|^7.
// Flat triangles give exact moments: integral of d = area * (centroid - c), integral of d d^T =
// area / 12 * (sum_i v_i v_i^T + (sum_i v_i)(sum_i v_i)^T) with v_i = vertex_i - c.
#include "sdf/winding_number.h"

#include "core/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace meldrt {
namespace {

constexpr double kInvFourPi = 0.25 / std::numbers::pi;

double cornerRadius(const gpu::BvhNode& box, const glm::dvec3& centre) {
    // The farthest box corner from centre bounds the distance to every vertex inside the box.
    const glm::dvec3 far = glm::max(glm::abs(glm::dvec3(box.lo) - centre), glm::abs(glm::dvec3(box.hi) - centre));
    return glm::length(far);
}

} // namespace

double triangleSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& p) {
    const glm::dvec3 u = a - p, v = b - p, w = c - p;
    const double lu = glm::length(u), lv = glm::length(v), lw = glm::length(w);
    const double num = glm::dot(u, glm::cross(v, w));
    const double den = lu * lv * lw + glm::dot(u, v) * lw + glm::dot(v, w) * lu + glm::dot(w, u) * lv;
    return 2.0 * std::atan2(num, den);
}

double exactWindingNumber(const Mesh& mesh, const glm::dvec3& p) {
    double sum = 0.0;
    for (const glm::uvec3& t : mesh.triangles)
        sum += triangleSolidAngle(glm::dvec3(mesh.positions[t.x]), glm::dvec3(mesh.positions[t.y]),
                                  glm::dvec3(mesh.positions[t.z]), p);
    return sum * kInvFourPi;
}

WindingNumber::WindingNumber(const Mesh& mesh, double beta) : beta_(beta) {
    if (!(beta > 1.0) || !std::isfinite(beta)) throw Error("winding number: beta must be finite and > 1");
    const TriangleBvh bvh = buildTriangleBvh(mesh);
    corners_.reserve(bvh.triangleOrder.size() * 3);
    for (uint32_t t : bvh.triangleOrder)
        for (int k = 0; k < 3; ++k) corners_.push_back(glm::dvec3(mesh.positions[mesh.triangles[t][k]]));
    nodes_.resize(bvh.nodes.size());
    // Children always come after their parent, so a reverse sweep sees them first.
    for (size_t i = bvh.nodes.size(); i-- > 0;) {
        const gpu::BvhNode& src = bvh.nodes[i];
        Node& node = nodes_[i];
        node.first = src.first;
        node.count = src.count;
        if (src.count > 0 || gpu::isEmptyBvhRoot(src)) buildLeaf(node, src);
        else mergeChildren(node);
        node.radius = std::min(node.radius, cornerRadius(src, node.centre));
    }
}

void WindingNumber::buildLeaf(Node& node, const gpu::BvhNode& src) {
    double area = 0.0;
    glm::dvec3 weighted(0.0);
    std::array<glm::dvec3, kTriangleLeafSize> centroids{};
    std::array<glm::dvec3, kTriangleLeafSize> areaNormals{};
    for (uint32_t k = 0; k < src.count; ++k) {
        const glm::dvec3* v = &corners_[3 * size_t(src.first + k)];
        areaNormals[k] = 0.5 * glm::cross(v[1] - v[0], v[2] - v[0]);
        centroids[k] = (v[0] + v[1] + v[2]) / 3.0;
        const double a = glm::length(areaNormals[k]);
        area += a;
        weighted += a * centroids[k];
        node.normalSum += areaNormals[k];
    }
    // Zero-area leaves (degenerate triangles) contribute nothing; any centre will do.
    node.area = area;
    node.centre = area > 0.0 ? weighted / area : 0.5 * (glm::dvec3(src.lo) + glm::dvec3(src.hi));
    for (uint32_t k = 0; k < src.count; ++k) {
        node.moment += glm::outerProduct(centroids[k] - node.centre, areaNormals[k]);
        const glm::dvec3* v = &corners_[3 * size_t(src.first + k)];
        const glm::dvec3 a = v[0] - node.centre, b = v[1] - node.centre, c = v[2] - node.centre, sum = a + b + c;
        const glm::dmat3 dd = (glm::outerProduct(a, a) + glm::outerProduct(b, b) + glm::outerProduct(c, c) +
                               glm::outerProduct(sum, sum)) / 12.0; // times area below, via areaNormals
        for (int j = 0; j < 3; ++j) node.second[j] += dd * areaNormals[k][j];
        for (int i = 0; i < 3; ++i) node.radius = std::max(node.radius, glm::length(v[i] - node.centre));
    }
}

void WindingNumber::mergeChildren(Node& node) {
    const Node& l = nodes_[node.first];
    const Node& r = nodes_[node.first + 1];
    node.area = l.area + r.area;
    node.centre = node.area > 0.0 ? (l.area * l.centre + r.area * r.centre) / node.area : 0.5 * (l.centre + r.centre);
    node.normalSum = l.normalSum + r.normalSum;
    // Moving the reference point from c_child to c: d = d_child + s with s = c_child - c.
    for (const Node* child : {&l, &r}) {
        const glm::dvec3 s = child->centre - node.centre;
        node.moment += child->moment + glm::outerProduct(s, child->normalSum);
        for (int j = 0; j < 3; ++j) {
            const glm::dvec3 mj = child->moment[j]; // integral of d_child n_j
            node.second[j] += child->second[j] + glm::outerProduct(s, mj) + glm::outerProduct(mj, s) +
                              glm::outerProduct(s, s) * child->normalSum[j];
        }
    }
    node.radius = std::max(glm::length(l.centre - node.centre) + l.radius, glm::length(r.centre - node.centre) + r.radius);
}

double WindingNumber::farField(const Node& node, const glm::dvec3& p) const {
    const glm::dvec3 r = node.centre - p;
    const double r2 = glm::dot(r, r);
    const double inv = 1.0 / std::sqrt(r2);
    const double inv3 = inv * inv * inv;
    const double inv5 = inv3 / r2, inv7 = inv5 / r2;
    const glm::dmat3& m = node.moment;
    const double first = (m[0][0] + m[1][1] + m[2][2]) * inv3 - 3.0 * glm::dot(r, m * r) * inv5;
    // Second order: T's contractions over (k, j) (equal to those over (l, j), T being symmetric
    // in k and l), over (k, l), and with r three times.
    glm::dvec3 kj(0.0), kl(0.0);
    double rrr = 0.0;
    for (int j = 0; j < 3; ++j) {
        const glm::dmat3& t = node.second[j];
        kj += glm::dvec3(t[0][j], t[1][j], t[2][j]); // row j of T[j]
        kl[j] = t[0][0] + t[1][1] + t[2][2];
        rrr += r[j] * glm::dot(r, t * r);
    }
    const double second = 0.5 * (-3.0 * (2.0 * glm::dot(kj, r) + glm::dot(kl, r)) * inv5 + 15.0 * rrr * inv7);
    return glm::dot(node.normalSum, r) * inv3 + first + second;
}

double WindingNumber::operator()(const glm::dvec3& p) const {
    double sum = 0.0;
    std::array<uint32_t, 2 * gpu::BVH_MAX_DEPTH + 2> stack{};
    uint32_t top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = nodes_[stack[--top]];
        const double dist = glm::length(node.centre - p);
        if (dist > beta_ * node.radius) {
            sum += farField(node, p);
        } else if (node.count > 0) {
            for (uint32_t k = 0; k < node.count; ++k) {
                const glm::dvec3* v = &corners_[3 * size_t(node.first + k)];
                sum += triangleSolidAngle(v[0], v[1], v[2], p);
            }
        } else {
            stack[top++] = node.first;
            stack[top++] = node.first + 1;
        }
    }
    return sum * kInvFourPi;
}

} // namespace meldrt
