// Adaptive winding-number classification of a grid's voxels (see winding_sign.h).
//
// Cubes live on an extended lattice of voxel indices 0..top (top a multiple of the first cube
// size, so it may pass n - 1; w is defined everywhere, and voxels past n - 1 are simply not
// written). Every corner of every cube of 2 voxels or more has even indices, so one array at
// half resolution caches all corner values and each is evaluated once. Each cube writes only
// its half-open box [o, o + s) (closed at the lattice's top), so the boxes tile the grid
// without overlap and the parallel writes never collide.
#include "sdf/winding_sign.h"

#include "sdf/winding_number.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <cmath>

namespace meldrt {
namespace {

constexpr uint32_t kFirstCube = 16; // voxels per side of the first cubes

class Classifier {
public:
    Classifier(const Mesh& mesh, const DenseGrid& dist, float band)
        : w_(mesh), dist_(dist), band_(band), n_(dist.resolution),
          top_((n_ - 1 + kFirstCube - 1) / kFirstCube * kFirstCube), half_(top_ / 2 + 1),
          cache_(size_t(half_) * half_ * half_, 0.0f), requested_(cache_.size(), 0),
          inside_(size_t(n_) * n_ * n_, 0) {}

    std::vector<uint8_t> run(WindingSignStats* stats);

private:
    glm::dvec3 position(const glm::uvec3& i) const { return (glm::dvec3(i) + 0.5) / double(n_) - 0.5; }
    size_t cacheIndex(const glm::uvec3& i) const { return (size_t(i.z / 2) * half_ + i.y / 2) * half_ + i.x / 2; }
    double unsignedDistance(const glm::uvec3& i) const;
    void evaluateCorners(const std::vector<glm::uvec3>& cubes, uint32_t s);
    bool resolve(const glm::uvec3& o, uint32_t s);
    void fill(const glm::uvec3& o, uint32_t s, uint8_t value);
    void evaluateBox(const glm::uvec3& o, uint32_t s);
    uint32_t boxEnd(uint32_t o, uint32_t s) const { return std::min(o + s == top_ ? o + s + 1 : o + s, n_); }

    WindingNumber w_;
    const DenseGrid& dist_;
    double band_;
    uint32_t n_, top_, half_;
    std::vector<float> cache_;
    std::vector<uint8_t> requested_;
    std::vector<uint8_t> inside_;
    std::atomic<uint64_t> evaluations_{0};
};

// A lower bound for lattice points past the grid: the nearest voxel's distance minus the gap.
double Classifier::unsignedDistance(const glm::uvec3& i) const {
    const glm::uvec3 c = glm::min(i, glm::uvec3(n_ - 1));
    const double d = std::min(double(std::abs(dist_.at(c.x, c.y, c.z))), band_);
    return d - glm::length(glm::dvec3(i - c)) / double(n_);
}

void Classifier::evaluateCorners(const std::vector<glm::uvec3>& cubes, uint32_t s) {
    std::vector<glm::uvec3> todo;
    for (const glm::uvec3& o : cubes)
        for (uint32_t k = 0; k < 8; ++k) {
            const glm::uvec3 c = o + s * glm::uvec3(k & 1, (k >> 1) & 1, k >> 2);
            uint8_t& flag = requested_[cacheIndex(c)];
            if (!flag) todo.push_back(c);
            flag = 1;
        }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, todo.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) cache_[cacheIndex(todo[k])] = float(w_(position(todo[k])));
    });
    evaluations_ += todo.size();
}

// True (and the box filled) when no surface can enter the cube and its corners agree with margin.
bool Classifier::resolve(const glm::uvec3& o, uint32_t s) {
    const double halfDiagonal = 0.5 * std::sqrt(3.0) * double(s) / double(n_);
    float lo = 1e30f, hi = -1e30f;
    for (uint32_t k = 0; k < 8; ++k) {
        const glm::uvec3 c = o + s * glm::uvec3(k & 1, (k >> 1) & 1, k >> 2);
        if (!(unsignedDistance(c) > halfDiagonal)) return false;
        lo = std::min(lo, cache_[cacheIndex(c)]);
        hi = std::max(hi, cache_[cacheIndex(c)]);
    }
    if (lo > 0.5 + kWindingSignMargin) fill(o, s, 1);
    else if (hi < 0.5 - kWindingSignMargin) fill(o, s, 0);
    else return false;
    return true;
}

void Classifier::fill(const glm::uvec3& o, uint32_t s, uint8_t value) {
    for (uint32_t z = o.z; z < boxEnd(o.z, s); ++z)
        for (uint32_t y = o.y; y < boxEnd(o.y, s); ++y)
            for (uint32_t x = o.x; x < boxEnd(o.x, s); ++x) inside_[dist_.index(x, y, z)] = value;
}

void Classifier::evaluateBox(const glm::uvec3& o, uint32_t s) {
    uint64_t count = 0;
    for (uint32_t z = o.z; z < boxEnd(o.z, s); ++z)
        for (uint32_t y = o.y; y < boxEnd(o.y, s); ++y)
            for (uint32_t x = o.x; x < boxEnd(o.x, s); ++x, ++count)
                inside_[dist_.index(x, y, z)] = w_(position(glm::uvec3(x, y, z))) > 0.5 ? 1 : 0;
    evaluations_ += count;
}

std::vector<uint8_t> Classifier::run(WindingSignStats* stats) {
    std::vector<glm::uvec3> cubes;
    for (uint32_t z = 0; z < top_; z += kFirstCube)
        for (uint32_t y = 0; y < top_; y += kFirstCube)
            for (uint32_t x = 0; x < top_; x += kFirstCube) cubes.emplace_back(x, y, z);
    for (uint32_t s = kFirstCube; s >= 2 && !cubes.empty(); s /= 2) {
        evaluateCorners(cubes, s);
        std::vector<uint8_t> resolved(cubes.size(), 0);
        tbb::parallel_for(tbb::blocked_range<size_t>(0, cubes.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t k = r.begin(); k != r.end(); ++k) resolved[k] = resolve(cubes[k], s) ? 1 : 0;
        });
        std::vector<glm::uvec3> next;
        const uint32_t h = s / 2;
        for (size_t k = 0; k < cubes.size(); ++k) {
            if (resolved[k]) continue;
            if (s == 2) { next.push_back(cubes[k]); continue; } // left for per-voxel evaluation
            for (uint32_t c = 0; c < 8; ++c) next.push_back(cubes[k] + h * glm::uvec3(c & 1, (c >> 1) & 1, c >> 2));
        }
        cubes.swap(next);
        if (s == 2) break;
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, cubes.size(), 16), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) evaluateBox(cubes[k], 2);
    });
    if (stats) stats->evaluations = evaluations_.load();
    return std::move(inside_);
}

} // namespace

std::vector<uint8_t> windingInside(const Mesh& mesh, const DenseGrid& unsignedDistance, float band,
                                   WindingSignStats* stats) {
    Classifier classifier(mesh, unsignedDistance, band);
    return classifier.run(stats);
}

} // namespace meldrt
