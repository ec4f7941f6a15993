// Mesh checks shared by the SDF unit tests.
#pragma once

#include "scene/mesh.h"

#include <cstddef>
#include <map>
#include <tuple>
#include <utility>
#include <vector>

namespace meldrt::test {

// Edges (vertices welded by exact position) not used exactly once in each direction: 0 for a
// closed, consistently oriented mesh.
inline size_t openEdgeCount(const Mesh& m) {
    std::map<std::tuple<float, float, float>, uint32_t> weld;
    std::vector<uint32_t> id(m.positions.size());
    for (size_t i = 0; i < m.positions.size(); ++i) {
        const glm::vec3& p = m.positions[i];
        id[i] = weld.emplace(std::make_tuple(p.x, p.y, p.z), uint32_t(weld.size())).first->second;
    }
    std::map<std::pair<uint32_t, uint32_t>, int> directed;
    for (const glm::uvec3& t : m.triangles)
        for (int k = 0; k < 3; ++k) ++directed[{id[t[k]], id[t[(k + 1) % 3]]}];
    size_t open = 0;
    for (const auto& [edge, count] : directed) {
        auto back = directed.find({edge.second, edge.first});
        if (count != 1 || back == directed.end() || back->second != 1) ++open;
    }
    return open;
}

} // namespace meldrt::test
