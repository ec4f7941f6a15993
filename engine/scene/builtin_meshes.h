// Generated meshes: the built-in meshes of the scene format and the meshes of SDF primitives.
// All are closed (except the plane), wound counter-clockwise seen from outside, with outward normals.
#pragma once

#include "scene/mesh.h"

namespace meldrt {

Mesh makePlaneMesh();                    // square [-0.5, 0.5]^2 in XZ at y = 0, normal +Y
Mesh makeSphereMesh(float radius = 0.4f); // UV sphere centred at the origin
Mesh makeBoxMesh(float halfExtent = 0.4f); // axis-aligned cube, flat face normals
Mesh makeCapsuleMesh(float radius = 0.2f, float halfLength = 0.2f);      // segment along Y
Mesh makeTorusMesh(float majorRadius = 0.28f, float minorRadius = 0.12f); // ring in the XZ plane

} // namespace meldrt
