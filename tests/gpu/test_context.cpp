// Device selection and capability reporting, with the validation layer on.
#include "gpu/buffer.h"
#include "gpu/context.h"

#include <catch2/catch_test_macros.hpp>

using namespace meldrt;

TEST_CASE("auto picks the ray-tracing backend where the device has both RT pipeline and ray query", "[gpu][context]") {
    Context ctx({BackendKind::Auto, true});
    const DeviceReport& r = ctx.report();
    INFO(r.deviceName << " / " << r.driverName);
    CHECK(!r.deviceName.empty());
    CHECK(r.apiVersion >= VK_API_VERSION_1_2);
    bool both = r.rayTracingPipeline && r.rayQuery;
    CHECK(r.backend == (both ? BackendKind::RayTracing : BackendKind::Compute));
    CHECK(ctx.validationMessageCount() == 0);
}

TEST_CASE("compute backend enables no ray-tracing extension and round-trips a buffer", "[gpu][context]") {
    Context ctx({BackendKind::Compute, true});
    REQUIRE(ctx.backend() == BackendKind::Compute);
    CHECK(ctx.vkCmdTraceRaysKHR == nullptr);
    std::vector<uint32_t> data(1000);
    for (uint32_t i = 0; i < data.size(); ++i) data[i] = i * 7u;
    Buffer b = makeStorageBuffer(ctx, data, MemoryCategory::Other);
    CHECK(ctx.memoryStats().bytes[size_t(MemoryCategory::Other)] >= data.size() * 4);
    std::vector<uint32_t> back(data.size());
    b.download(back.data(), back.size() * 4);
    CHECK(back == data);
    CHECK(ctx.validationMessageCount() == 0);
}

TEST_CASE("forcing rt on a device with ray tracing works; memory is released", "[gpu][context]") {
    Context probe({BackendKind::Auto, false});
    if (!(probe.report().rayTracingPipeline && probe.report().rayQuery)) {
        CHECK_THROWS_AS(Context({BackendKind::RayTracing, false}), Error);
        return;
    }
    Context ctx({BackendKind::RayTracing, true});
    CHECK(ctx.backend() == BackendKind::RayTracing);
    {
        Buffer b(ctx, 4096, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryCategory::BrickData);
        CHECK(b.address() != 0);
        CHECK(ctx.memoryStats().bytes[size_t(MemoryCategory::BrickData)] >= 4096);
    }
    CHECK(ctx.memoryStats().bytes[size_t(MemoryCategory::BrickData)] == 0);
    CHECK(ctx.validationMessageCount() == 0);
}

TEST_CASE("validation messages are counted, so tests that check for none can fail", "[gpu][context]") {
    Context ctx({BackendKind::Compute, true});
    // A zero-sized buffer violates VUID-VkBufferCreateInfo-size-00912.
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = 0;
    info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkResult r = vkCreateBuffer(ctx.device(), &info, nullptr, &buffer);
    if (r == VK_SUCCESS && buffer) vkDestroyBuffer(ctx.device(), buffer, nullptr);
    CHECK(ctx.validationMessageCount() >= 1);
}
