// VK_CHECK: Vulkan results at the API boundary become meldrt::Error with the call and location.
#pragma once

#include "core/error.h"

#include <vulkan/vulkan.h>

#include <string>

namespace meldrt {

std::string vkResultName(VkResult result);

[[noreturn]] void throwVkError(VkResult result, const char* call, const char* file, int line);

} // namespace meldrt

#define VK_CHECK(call)                                                                        \
    do {                                                                                      \
        VkResult vkCheckResult_ = (call);                                                     \
        if (vkCheckResult_ != VK_SUCCESS) ::meldrt::throwVkError(vkCheckResult_, #call, __FILE__, __LINE__); \
    } while (0)
