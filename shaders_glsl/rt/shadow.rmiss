#version 460
// Shadow miss: the light is visible.
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_ray_query : require

layout(location = 1) rayPayloadInEXT uint occludedPayload;

void main() { occludedPayload = 0u; }
