// Replays the fuzzers' inputs through the same harness functions (tests/fuzz/fuzz_inputs.h) in the
// normal and the ASan/UBSan builds, without libFuzzer:
//  - tests/fuzz/regressions/<target>/: every input that once crashed, hung, leaked or threw a
//    non-meldrt exception must now load or fail with meldrt::Error (a crash fails the run);
//    where X.expect exists next to input X, X must be rejected with a message containing that
//    file's first line (so the test shows the fix itself catches it, not a later failure);
//    files listed in that folder's KNOWN_OPEN are unfixed reproducers and are only reported;
//  - tests/fuzz/corpus/<target>/: the seeds must load, except those named reject_*, which must be
//    rejected; this keeps the seeds meaningful and shows the harness really reaches the loaders.
#include "../fuzz/fuzz_inputs.h"

#include <catch2/catch_test_macros.hpp>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

using Replay = bool (*)(const uint8_t*, size_t, std::string*);

struct Target {
    const char* name;
    Replay replay;
};

const Target kTargets[] = {{"scene", &meldrt::fuzz::replayScene},
                           {"gltf", &meldrt::fuzz::replayGltf},
                           {"exr", &meldrt::fuzz::replayExr},
                           {"png", &meldrt::fuzz::replayPng}};

const fs::path kFuzzDir = fs::path(MELDRT_SOURCE_DIR) / "tests" / "fuzz";

std::vector<uint8_t> readAll(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool isInput(const fs::path& p) {
    const std::string name = p.filename().string();
    return fs::is_regular_file(p) && name != "KNOWN_OPEN" && name.rfind("README", 0) != 0 && p.extension() != ".expect";
}

std::vector<fs::path> inputsIn(const fs::path& dir) {
    std::vector<fs::path> files;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return files;
    for (const auto& e : fs::directory_iterator(dir))
        if (isInput(e.path())) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    return files;
}

std::set<std::string> knownOpen(const fs::path& dir) {
    std::set<std::string> names;
    std::ifstream in(dir / "KNOWN_OPEN");
    for (std::string line; std::getline(in, line);) {
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
        while (!line.empty() && std::isspace(static_cast<unsigned char>(line.front()))) line.erase(0, 1);
        if (!line.empty()) names.insert(line);
    }
    return names;
}

// Any exception other than meldrt::Error escapes replay(): report it with the file name.
bool replayFile(const Target& t, const fs::path& file, std::string& failure, std::string* error = nullptr) {
    const std::vector<uint8_t> bytes = readAll(file);
    try {
        return t.replay(bytes.data(), bytes.size(), error);
    } catch (const std::exception& e) {
        failure = std::string("non-meldrt exception: ") + e.what();
    } catch (...) {
        failure = "non-std exception";
    }
    return false;
}

} // namespace

TEST_CASE("fuzz regressions: every saved crash input now loads or fails with meldrt::Error", "[fuzz]") {
    size_t replayed = 0;
    for (const Target& t : kTargets) {
        const fs::path dir = kFuzzDir / "regressions" / t.name;
        const std::set<std::string> open = knownOpen(dir);
        for (const fs::path& file : inputsIn(dir)) {
            if (open.count(file.filename().string())) {
                WARN("not replayed (unfixed, listed in KNOWN_OPEN): " << file.string());
                continue;
            }
            INFO(file.string());
            std::string failure, error;
            const bool loaded = replayFile(t, file, failure, &error);
            CHECK(failure == "");
            fs::path expectFile = file;
            expectFile += ".expect";
            if (fs::exists(expectFile)) {
                std::ifstream in(expectFile);
                std::string expected;
                std::getline(in, expected);
                INFO("error: " << error);
                CHECK_FALSE(loaded);
                CHECK(!expected.empty());
                CHECK(error.find(expected) != std::string::npos);
            }
            ++replayed;
        }
        for (const std::string& name : open) {
            INFO("KNOWN_OPEN names a missing file: " << (dir / name).string());
            CHECK(fs::exists(dir / name));
        }
    }
    // The folders hold the fixed findings (docs/fuzzing.md); an empty replay means a wrong path.
    CHECK(replayed > 0);
}

TEST_CASE("fuzz seed corpora: seeds load, reject_* seeds are rejected", "[fuzz]") {
    for (const Target& t : kTargets) {
        const std::vector<fs::path> files = inputsIn(kFuzzDir / "corpus" / t.name);
        INFO("target " << t.name);
        CHECK(files.size() >= 3);
        for (const fs::path& file : files) {
            INFO(file.string());
            std::string failure;
            const bool loaded = replayFile(t, file, failure);
            CHECK(failure == "");
            const bool expectReject = file.filename().string().rfind("reject_", 0) == 0;
            CHECK(loaded == !expectReject);
        }
    }
}
