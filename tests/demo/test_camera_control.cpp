// The demo's interactive camera: it starts and resets to the scene's camera exactly (the
// screenshot test relies on that) and orbit/zoom/fly keep their invariants.
#include "demo/camera_control.h"

#include <catch2/catch_approx.hpp>
#include <catch2/catch_test_macros.hpp>

#include <cmath>

using namespace meldrt;
using Catch::Approx;

namespace {
Camera sceneCamera() {
    Camera c;
    c.position = {0.2f, 1.2f, 3.0f};
    c.target = {0.1f, -0.25f, 0.2f};
    return c;
}
bool same(const Camera& a, const Camera& b) {
    return a.position == b.position && a.target == b.target && a.up == b.up && a.fovYDeg == b.fovYDeg;
}
float elevationDeg(const Camera& c) {
    glm::vec3 d = glm::normalize(c.position - c.target);
    return glm::degrees(std::asin(glm::dot(d, glm::normalize(c.up))));
}
} // namespace

TEST_CASE("camera control starts at and resets to the scene camera exactly") {
    CameraControl cam(sceneCamera());
    CHECK(same(cam.camera(), sceneCamera()));
    cam.orbit(0.5f, 0.2f);
    cam.zoom(2.0f);
    cam.fly({0.1f, 0.2f, 0.3f});
    CHECK_FALSE(same(cam.camera(), sceneCamera()));
    cam.reset();
    CHECK(same(cam.camera(), sceneCamera()));
}

TEST_CASE("orbit keeps target and distance and stops short of the poles") {
    CameraControl cam(sceneCamera());
    float distance = glm::length(sceneCamera().position - sceneCamera().target);
    float before = elevationDeg(cam.camera());
    cam.orbit(0.7f, 0.1f);
    CHECK(cam.camera().target == sceneCamera().target);
    CHECK(glm::length(cam.camera().position - cam.camera().target) == Approx(distance).epsilon(1e-5));
    CHECK(elevationDeg(cam.camera()) == Approx(before + glm::degrees(0.1f)).margin(1e-3));
    cam.orbit(0.0f, 10.0f);
    CHECK(elevationDeg(cam.camera()) == Approx(89.0f).margin(1e-2));
    cam.orbit(0.0f, -20.0f);
    CHECK(elevationDeg(cam.camera()) == Approx(-89.0f).margin(1e-2));
}

TEST_CASE("zoom scales the distance to the target, fly moves position and target together") {
    CameraControl cam(sceneCamera());
    float distance = glm::length(sceneCamera().position - sceneCamera().target);
    cam.zoom(1.0f);
    CHECK(glm::length(cam.camera().position - cam.camera().target) == Approx(distance * 0.9f).epsilon(1e-5));
    CHECK(cam.camera().target == sceneCamera().target);
    cam.zoom(-1000.0f); // clamped, never NaN or infinite
    CHECK(std::isfinite(cam.camera().position.x));

    cam.reset();
    cam.fly({0.0f, 0.0f, 0.5f}); // half the distance forward
    glm::vec3 forward = glm::normalize(sceneCamera().target - sceneCamera().position);
    glm::vec3 moved = cam.camera().target - sceneCamera().target;
    CHECK(glm::length(moved) == Approx(0.5f * distance).epsilon(1e-5));
    CHECK(glm::dot(glm::normalize(moved), forward) == Approx(1.0f).epsilon(1e-5));
    CHECK(glm::length((cam.camera().position - sceneCamera().position) - moved) < 1e-5f);
}
