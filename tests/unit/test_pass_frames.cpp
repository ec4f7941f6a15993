// passFrame: the one table of what each pipeline's triangle and SDF stages render, shared by
// `meldrt render --pass` and the demo's pass views.
#include "core/error.h"
#include "frame/frame_setup.h"

#include <catch2/catch_test_macros.hpp>

using namespace meldrt;

namespace {

FrameDesc base(PipelineKind p) {
    FrameDesc d;
    d.width = 64;
    d.height = 36;
    d.timeS = 0.25f;
    d.pipeline = p;
    d.scheme = HybridScheme::Thesis; // carried through unchanged
    d.regionDepth = 3;
    return d;
}

} // namespace

TEST_CASE("passFrame gives each pipeline's stages", "[frame]") {
    const PipelineKind all[] = {PipelineKind::Triangle, PipelineKind::SdfOnly, PipelineKind::HybridA, PipelineKind::HybridB};
    for (PipelineKind p : all) {
        FrameDesc b = base(p);
        FrameDesc c = passFrame(b, PassKind::Composite);
        CHECK(c.pipeline == p);
        CHECK(!c.brickSdfOnly);
        CHECK(c.fineGrids == b.fineGrids);
        FrameDesc t = passFrame(b, PassKind::Triangle);
        CHECK(t.pipeline == PipelineKind::Triangle);
        // Everything but the stage is the base frame's.
        for (const FrameDesc& d : {c, t, passFrame(b, PassKind::Sdf)}) {
            CHECK(d.width == b.width);
            CHECK(d.height == b.height);
            CHECK(d.timeS == b.timeS);
            CHECK(d.scheme == b.scheme);
            CHECK(d.regionDepth == b.regionDepth);
        }
    }
    // The SDF stage: Hybrid-B's brick set alone; Hybrid-A's coarse grids through the SDF-only
    // pipeline; SDF-only's own fine grids; the triangle pipeline has none, so the baseline.
    FrameDesc b = passFrame(base(PipelineKind::HybridB), PassKind::Sdf);
    CHECK(b.pipeline == PipelineKind::HybridB);
    CHECK(b.brickSdfOnly);
    FrameDesc a = passFrame(base(PipelineKind::HybridA), PassKind::Sdf);
    CHECK(a.pipeline == PipelineKind::SdfOnly);
    CHECK(!a.fineGrids);
    CHECK(needsCoarseGrids(a));
    CHECK(!needsFineGrids(a));
    for (PipelineKind p : {PipelineKind::SdfOnly, PipelineKind::Triangle}) {
        FrameDesc s = passFrame(base(p), PassKind::Sdf);
        CHECK(s.pipeline == PipelineKind::SdfOnly);
        CHECK(needsFineGrids(s));
        CHECK(!needsCoarseGrids(s));
    }
    CHECK_THROWS_AS(passFrame(base(PipelineKind::HybridA), PassKind::All), Error);
}
