// `meldrt bench --cold-start`: first-frame wall time of every backend x pipeline with an empty
// shader cache, each in a child `meldrt render` (see cold_start.cpp, docs/bench.md).
#pragma once

#include "bench.h"

#include <filesystem>
#include <string>
#include <vector>

namespace meldrt::bench {

struct ColdStartRow {
    std::string label;    // what was measured: "this build" or e.g. a commit
    std::string backend;  // rt | compute
    std::string pipeline; // triangle | sdf-only | hybrid-a | hybrid-b
    std::string status;   // "ok" or why there is no time
    double firstFrameS = -1.0; // the child's --stats frame wall time
    double setupS = -1.0;      // the rest of the child's wall time
    double processS = -1.0;    // the child's whole wall time
    double processCpuS = -1.0; // the child's user + system CPU time (all its threads): unlike wall
                               // times, hardly affected by other work on a shared CPU
    std::string loadAverage, measuredUtc, binary;
};

// The first three fields of /proc/loadavg, or "" where there is none (not Linux): others' load
// skews lavapipe timings, so reports record it.
std::string loadAverage();
// The host CPU as "<model name> x <logical CPUs>" from /proc/cpuinfo, or "" where there is none:
// lavapipe runs on it, and its ratios move with it (triangle traversal against field sampling).
std::string hostCpu();
// Now, as "YYYY-MM-DD HH:MM:SS UTC".
std::string utcNow();

// The pipelines measured by default, in table order.
const std::vector<std::string>& coldStartPipelines();

// Runs the children; logs go to workDir/cold-start-logs. argv0 locates this binary where
// /proc/self/exe does not.
std::vector<ColdStartRow> runColdStart(const BenchOptions& o, const std::filesystem::path& workDir,
                                       const std::filesystem::path& argv0);

void writeColdStartCsv(const std::vector<ColdStartRow>& rows, const std::filesystem::path& file);
// Rows of a CSV written by writeColdStartCsv; none if the file is missing.
std::vector<ColdStartRow> readColdStartCsv(const std::filesystem::path& file);
// The REPORT.md section: this run's rows, beside the baseline's where there is one.
std::string coldStartMarkdown(const std::vector<ColdStartRow>& rows, const std::vector<ColdStartRow>& baseline,
                              const std::string& baselineSource);

} // namespace meldrt::bench
