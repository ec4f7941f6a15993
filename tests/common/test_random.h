// Seeded random inputs shared by the CPU and GPU tests (deterministic: std::mt19937).
#pragma once

#include <glm/glm.hpp>

#include <cstdint>
#include <random>

namespace meldrt::test {

using Rng = std::mt19937;

inline float uniform(Rng& rng, float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }
inline uint32_t below(Rng& rng, uint32_t n) { return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng); }

inline glm::vec3 randomVec(Rng& rng, float lo, float hi) {
    return glm::vec3(uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi));
}

// Uniform on the unit sphere (rejection sampling of the unit ball, away from its centre).
inline glm::vec3 randomUnit(Rng& rng) {
    for (;;) {
        glm::vec3 v = randomVec(rng, -1.0f, 1.0f);
        float l = glm::length(v);
        if (l > 0.05f && l <= 1.0f) return v / l;
    }
}

} // namespace meldrt::test
