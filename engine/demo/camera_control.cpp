#include "demo/camera_control.h"

#include <glm/gtx/rotate_vector.hpp>

#include <algorithm>
#include <cmath>

namespace meldrt {

void CameraControl::orbit(float yaw, float pitch) {
    glm::vec3 up = glm::normalize(camera_.up);
    glm::vec3 offset = camera_.position - camera_.target;
    float distance = glm::length(offset);
    if (!(distance > 0.0f)) return;
    offset = glm::rotate(offset, -yaw, up);
    // Clamp the elevation to (-89, 89) degrees from the plane orthogonal to up.
    float elevation = std::asin(std::clamp(glm::dot(offset / distance, up), -1.0f, 1.0f));
    float limit = glm::radians(89.0f);
    float newElevation = std::clamp(elevation + pitch, -limit, limit);
    glm::vec3 right = glm::cross(offset, up);
    if (glm::length(right) > 1e-6f) offset = glm::rotate(offset, newElevation - elevation, glm::normalize(right));
    camera_.position = camera_.target + offset;
}

void CameraControl::zoom(float notches) {
    glm::vec3 offset = camera_.position - camera_.target;
    float distance = glm::length(offset);
    if (!(distance > 0.0f)) return;
    float next = std::clamp(distance * std::pow(0.9f, notches), 0.05f, 1000.0f);
    camera_.position = camera_.target + offset * (next / distance);
}

void CameraControl::fly(const glm::vec3& d) {
    glm::vec3 forward = camera_.target - camera_.position;
    float distance = glm::length(forward);
    if (!(distance > 0.0f)) return;
    forward /= distance;
    glm::vec3 right = glm::normalize(glm::cross(forward, camera_.up));
    glm::vec3 up = glm::cross(right, forward);
    glm::vec3 move = (right * d.x + up * d.y + forward * d.z) * distance;
    camera_.position += move;
    camera_.target += move;
}

} // namespace meldrt
