// The proximity query of thesis 3.1.3, shared by GLSL and C++: which instances may contribute to
// the blended field around one instance. A BVH over padded world boxes (built on the CPU by
// engine/accel/proximity_bvh.cpp) is walked depth-first with a fixed stack, collecting every
// instance whose padded box overlaps the querying instance's padded box.
//
// Data-access contract. The query never touches buffers itself; it calls
//   BvhNode fetchProximityNode(uint i);           // node i of the proximity BVH (root = 0)
//   uint    fetchProximityIndex(uint i);          // slot i of its leaf table -> instance id
//   GpuBox  fetchInstanceBounds(uint instanceIndex); // padded world box of an instance
// GLSL: the including shader defines these before including this file. C++: declared here in
// namespace meldrt::gpu and defined once, in engine/sdf/cpu_sdf_data.cpp (see CpuSdfData::Bind).
// Nodes use the BvhNode layout: count > 0 is a leaf over slots [first, first + count) of the
// leaf table, count == 0 an interior node with children first and first + 1; the empty BVH is a
// single node with count == 0 and first == 0 (see bvh_traversal.h). Boxes are closed (touching
// counts as overlapping); an empty box (lo > hi) overlaps nothing.
//
// The result (ContributorList):
//   ids[0] is always the querying instance (even if the BVH does not hold it or its box is
//   empty), followed by the other overlapping instances in increasing instance index, so the
//   order-dependent quadratic blend is deterministic however the tree is laid out.
//   At most MAX_BLEND_CONTRIBUTORS entries. When more than MAX_BLEND_CONTRIBUTORS - 1 others
//   overlap, the MAX_BLEND_CONTRIBUTORS - 1 whose boxes are nearest the query box are kept
//   (proximityBoxDistance below, ties by lower instance index), still listed in increasing
//   index, and overflow = 1. The array is never written past its end.
#ifndef MELDRT_SHARED_PROXIMITY_H
#define MELDRT_SHARED_PROXIMITY_H

#include "gpu_types.h"

MELDRT_NAMESPACE_BEGIN

// Median splits give depth ceil(log2 n) <= 32 for any uint count of instances.
SHARED_CONST uint PROXIMITY_MAX_DEPTH = 32u;
// The walk pushes at most one sibling per level it descends, so depth + 1 entries never overflow.
SHARED_CONST uint PROXIMITY_STACK_SIZE = PROXIMITY_MAX_DEPTH + 1u;
// Others kept besides the querying instance.
SHARED_CONST uint PROXIMITY_MAX_OTHERS = MAX_BLEND_CONTRIBUTORS - 1u;

struct ContributorList {
    uint ids[MAX_BLEND_CONTRIBUTORS];
    uint count;    // valid entries of ids: 1..MAX_BLEND_CONTRIBUTORS (consumers loop to count)
    uint overflow; // 1 when overlapping instances were dropped at the cap
};

#ifdef __cplusplus
BvhNode fetchProximityNode(uint i);
uint fetchProximityIndex(uint i);
uint fetchBlendBrick(uint i); // the entry records (CpuBrickData::records in C++)
GpuBox fetchInstanceBounds(uint instanceIndex);
#endif

SHARED_INLINE bool proximityBoxesOverlap(IN(vec3) aLo, IN(vec3) aHi, IN(vec3) bLo, IN(vec3) bHi) {
    return aLo.x <= bHi.x && bLo.x <= aHi.x && aLo.y <= bHi.y && bLo.y <= aHi.y && aLo.z <= bHi.z &&
           bLo.z <= aHi.z;
}

// Signed distance between two boxes: the Euclidean gap when they are apart, minus the
// penetration depth (the shortest translation that separates them) when they overlap. It is
// the signed distance from the origin to their Minkowski difference, a box centred at
// centre(b) - centre(a) with half-extent (extent(a) + extent(b)) / 2. The plain gap would be 0
// for every overlapping candidate and could not rank them; this measure ranks deeper overlaps
// (which the blend changes most) first.
SHARED_INLINE float proximityBoxDistance(IN(GpuBox) a, IN(GpuBox) b) {
    vec3 centre = 0.5f * (b.lo + b.hi) - 0.5f * (a.lo + a.hi);
    vec3 halfExtent = 0.5f * (a.hi - a.lo) + 0.5f * (b.hi - b.lo);
    vec3 q = abs(centre) - halfExtent;
    return length(max(q, vec3(0.0f))) + min(max(q.x, max(q.y, q.z)), 0.0f);
}

// True when candidate (da, ia) ranks before (db, ib): nearer, or as near with a lower index.
SHARED_INLINE bool proximityRanksBefore(float da, uint ia, float db, uint ib) {
    return da < db || (da == db && ia < ib);
}

// The best PROXIMITY_MAX_OTHERS candidates seen so far, in no particular order.
struct ProximityCandidates {
    uint ids[PROXIMITY_MAX_OTHERS];
    float dist[PROXIMITY_MAX_OTHERS];
    uint count; // filled entries
    uint total; // candidates offered, kept or not
};

SHARED_INLINE void proximityOffer(INOUT(ProximityCandidates) c, uint id, float d) {
    c.total += 1u;
    if (c.count < PROXIMITY_MAX_OTHERS) {
        c.ids[c.count] = id;
        c.dist[c.count] = d;
        c.count += 1u;
        return;
    }
    uint worst = 0u; // replace the worst kept entry if the newcomer ranks before it
    for (uint k = 1u; k < PROXIMITY_MAX_OTHERS; ++k)
        if (proximityRanksBefore(c.dist[worst], c.ids[worst], c.dist[k], c.ids[k])) worst = k;
    if (proximityRanksBefore(d, id, c.dist[worst], c.ids[worst])) {
        c.ids[worst] = id;
        c.dist[worst] = d;
    }
}

// The querying instance first, then the kept others sorted by index (insertion sort, <= 7).
SHARED_INLINE ContributorList proximityFinish(uint instanceIndex, IN(ProximityCandidates) c) {
    ContributorList list;
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) list.ids[k] = instanceIndex;
    list.count = 1u;
    for (uint k = 0u; k < c.count; ++k) { // c.count <= PROXIMITY_MAX_OTHERS
        uint id = c.ids[k];
        uint j = list.count;
        while (j > 1u && list.ids[j - 1u] > id) {
            list.ids[j] = list.ids[j - 1u];
            j -= 1u;
        }
        list.ids[j] = id;
        list.count += 1u;
    }
    list.overflow = c.total > c.count ? 1u : 0u;
    return list;
}

// Offers every instance of one leaf whose box overlaps the query box.
SHARED_INLINE void proximityVisitLeaf(IN(BvhNode) leaf, uint instanceIndex, IN(GpuBox) query,
                                      INOUT(ProximityCandidates) c) {
    for (uint k = 0u; k < leaf.count; ++k) {
        uint id = fetchProximityIndex(leaf.first + k);
        if (id == instanceIndex) continue;
        GpuBox box = fetchInstanceBounds(id);
        if (proximityBoxesOverlap(query.lo, query.hi, box.lo, box.hi))
            proximityOffer(c, id, proximityBoxDistance(query, box));
    }
}

SHARED_INLINE ContributorList gatherContributors(uint instanceIndex) {
    GpuBox query = fetchInstanceBounds(instanceIndex);
    ProximityCandidates c;
    c.count = 0u;
    c.total = 0u;
    for (uint k = 0u; k < PROXIMITY_MAX_OTHERS; ++k) {
        c.ids[k] = 0u;
        c.dist[k] = 0.0f;
    }
    // Nodes are read at two places only, the node visited and its two children from one loop
    // (each read site is per-lane, bounds-checked code in llvmpipe's compute shaders).
    uint stack[PROXIMITY_STACK_SIZE];
    uint sp = 0u;
    uint nodeIndex = 0u;
    bool root = true;
    bool haveNode = true;
    while (haveNode) {
        BvhNode node = fetchProximityNode(nodeIndex);
        if (root) {
            bool emptyTree = node.count == 0u && node.first == 0u;
            if (emptyTree || !proximityBoxesOverlap(node.lo, node.hi, query.lo, query.hi)) break;
            root = false;
        }
        if (node.count == 0u) {
            bool hc[2];
            SHARED_DONT_UNROLL for (uint k = 0u; k < 2u; ++k) {
                BvhNode child = fetchProximityNode(node.first + k);
                hc[k] = proximityBoxesOverlap(child.lo, child.hi, query.lo, query.hi);
            }
            bool hl = hc[0];
            bool hr = hc[1];
            if (hl && hr && sp < PROXIMITY_STACK_SIZE) { // never fails: depth <= PROXIMITY_MAX_DEPTH
                stack[sp] = node.first + 1u;
                sp += 1u;
            }
            if (hl || hr) {
                nodeIndex = hl ? node.first : node.first + 1u;
                continue;
            }
        } else {
            proximityVisitLeaf(node, instanceIndex, query, c);
        }
        haveNode = sp > 0u;
        if (haveNode) {
            sp -= 1u;
            nodeIndex = stack[sp];
        }
    }
    return proximityFinish(instanceIndex, c);
}

// Entry records, per frame (both backends, BINDING_BLEND_BRICKS): word e is the offset of entry e's
// record, which starts with the entry's contributor list as the CPU gathered it for the frame
// (ENTRY_RECORD_LIST_WORDS words: count, overflow, ids; appendEntryRecord writes it); selective
// Hybrid-B appends, on rt, the brick of each primitive of the entry's BLAS (bricks.rint), on
// compute the root and first leaf of its tree of slotted bricks (EntryBrickTrees). The CPU runs
// gatherContributors, the same code on the same data, so an intersection or a shading reads the
// very list it would gather, without a proximity walk per ray.
SHARED_CONST uint ENTRY_RECORD_LIST_WORDS = 2u + MAX_BLEND_CONTRIBUTORS;

// (Shaders without resources.glsl, such as the GPU test kernels, have no record buffer.)
#if defined(__cplusplus) || defined(MELDRT_RESOURCES_GLSL)
SHARED_INLINE ContributorList entryRecordContributors(uint record) {
    ContributorList list;
    list.count = fetchBlendBrick(record);
    list.overflow = fetchBlendBrick(record + 1u);
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) list.ids[k] = fetchBlendBrick(record + 2u + k);
    return list;
}
#endif

// Where a shader needs an entry's contributors: rt_common.glsl and compute/trace.comp read them
// from the entry records; C++ gathers them.
#ifndef MELDRT_ENTRY_CONTRIBUTORS
#define MELDRT_ENTRY_CONTRIBUTORS(entry) gatherContributors(entry)
#endif

MELDRT_NAMESPACE_END

#endif
