// Interactive camera of the demo: orbit around the target, zoom towards it, fly with WASD.
// Starts as (and resets to) the scene's camera exactly, so an untouched demo frame matches a
// headless render of the same scene.
#pragma once

#include "scene/scene.h"

namespace meldrt {

class CameraControl {
public:
    explicit CameraControl(const Camera& home) : home_(home), camera_(home) {}

    const Camera& camera() const { return camera_; }
    void reset() { camera_ = home_; }

    // Rotates the position around the target: yaw about the camera's up axis, pitch about its
    // right axis (radians). Pitch stops short of the poles so the view never flips.
    void orbit(float yaw, float pitch);
    // Moves towards the target by a factor per wheel notch (positive = closer).
    void zoom(float notches);
    // Moves position and target together in camera space (right, up, forward), in units of
    // the distance to the target so the speed suits any scene scale.
    void fly(const glm::vec3& cameraSpaceDelta);

private:
    Camera home_;
    Camera camera_;
};

} // namespace meldrt
