// `meldrt bench --cold-start`: the first frame of every backend x pipeline with an empty shader
// cache. Each case is a child `meldrt render` of the default scene (so nothing compiled by an
// earlier case helps a later one) with MESA_SHADER_CACHE_DIR set to a fresh, empty folder of its
// own; lavapipe (llvmpipe) compiles a pipeline's shaders at its first dispatch, so the first
// frame carries the whole compile. Rows of a baseline CSV (measured the same way with an older
// binary, see docs/bench.md) are shown beside this run's.
#include "cold_start.h"

#include "core/error.h"
#include "core/platform.h"

#include <sys/wait.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

namespace meldrt::bench {

std::string loadAverage() {
    std::ifstream f("/proc/loadavg");
    std::string a, b, c;
    if (!(f >> a >> b >> c)) return "";
    return a + " " + b + " " + c;
}

std::string hostCpu() {
    std::ifstream f("/proc/cpuinfo");
    std::string line, model;
    int cpus = 0;
    while (std::getline(f, line)) {
        if (line.rfind("processor", 0) == 0) ++cpus;
        if (model.empty() && line.rfind("model name", 0) == 0) {
            size_t colon = line.find(':');
            if (colon != std::string::npos) model = line.substr(line.find_first_not_of(" \t", colon + 1));
        }
    }
    if (model.empty() || cpus == 0) return "";
    return model + " x " + std::to_string(cpus);
}

std::string utcNow() {
    std::time_t t = std::time(nullptr);
    char buf[64];
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
    return buf;
}

namespace {

const char* kCsvHeader =
    "label,backend,pipeline,status,first_frame_s,setup_s,process_s,process_cpu_s,load_average,measured_utc,binary";

// Single-quoted for the POSIX shell std::system runs.
std::string shellQuote(const std::string& s) {
    std::string out = "'";
    for (char c : s) {
        if (c == '\'') out += "'\\''";
        else out += c;
    }
    return out + "'";
}

std::string fmtSeconds(double v) {
    if (!(v >= 0.0)) return "";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

// The running binary (Linux), else the name it was started by.
std::filesystem::path selfBinary(const std::filesystem::path& argv0) {
    std::error_code ec;
    std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec && !p.empty()) return p;
    return std::filesystem::absolute(argv0);
}

std::vector<std::string> splitCsvLine(const std::string& line) {
    std::vector<std::string> out;
    std::string cur;
    bool quoted = false;
    for (size_t i = 0; i < line.size(); ++i) {
        char c = line[i];
        if (quoted) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
                cur += '"';
                ++i;
            } else if (c == '"') quoted = false;
            else cur += c;
        } else if (c == '"') quoted = true;
        else if (c == ',') {
            out.push_back(cur);
            cur.clear();
        } else cur += c;
    }
    out.push_back(cur);
    return out;
}

std::string csvField(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

double parseSeconds(const std::string& s) {
    if (s.empty()) return -1.0;
    try {
        return std::stod(s);
    } catch (...) {
        return -1.0;
    }
}

} // namespace

const std::vector<std::string>& coldStartPipelines() {
    static const std::vector<std::string> p = {"triangle", "sdf-only", "hybrid-a", "hybrid-b"};
    return p;
}

std::vector<ColdStartRow> runColdStart(const BenchOptions& o, const std::filesystem::path& workDir,
                                       const std::filesystem::path& argv0) {
    std::filesystem::path binary = o.coldStartBinary.empty() ? selfBinary(argv0) : std::filesystem::absolute(o.coldStartBinary);
    if (!std::filesystem::is_regular_file(binary))
        throw InputError(binary.string(), "--cold-start-binary", "binary not found");
    if (!std::filesystem::is_regular_file(o.coldStartScene))
        throw InputError(o.coldStartScene.string(), "--cold-start-scene", "scene file not found");
    std::vector<std::string> backends;
    if (o.backend == "all" || o.backend == "rt") backends.push_back("rt");
    if (o.backend == "all" || o.backend == "compute") backends.push_back("compute");
    if (o.backend == "auto") backends.push_back("auto");
    std::filesystem::path logs = workDir / "cold-start-logs";
    std::filesystem::create_directories(logs);
    std::vector<ColdStartRow> rows;
    const std::regex frameRe("frame ([0-9.]+) ms wall");
    for (const std::string& backend : backends) {
        for (const std::string& pipeline : o.coldStartPipelines) {
            ColdStartRow r;
            r.label = o.coldStartLabel;
            r.backend = backend;
            r.pipeline = pipeline;
            r.binary = binary.string();
            std::string name = backend + "-" + pipeline;
            // A fresh, empty cache of its own: nothing compiled before can be reused.
            std::filesystem::path cache = workDir / ("mesa-cache-" + name);
            std::filesystem::remove_all(cache);
            std::filesystem::create_directories(cache);
            std::filesystem::path log = logs / (name + ".log");
            std::filesystem::path exr = workDir / (name + ".exr");
            std::filesystem::path cpu = workDir / (name + ".cpu");
            // The POSIX shell's `times` prints its children's CPU times (second line) after the child.
            std::string cmd = "MESA_SHADER_CACHE_DIR=" + shellQuote(cache.string()) +
                              " MESA_SHADER_CACHE_DISABLE=false " + shellQuote(binary.string()) + " render " +
                              shellQuote(o.coldStartScene.string()) + " -o " + shellQuote(exr.string()) +
                              " --backend " + backend + " --pipeline " + pipeline + " --stats" +
                              (o.validation ? " --validation" : "") + " > " + shellQuote(log.string()) +
                              " 2>&1; rc=$?; times > " + shellQuote(cpu.string()) + "; exit $rc";
            std::fprintf(stderr, "[bench] cold start: %s %s ...\n", backend.c_str(), pipeline.c_str());
            r.loadAverage = loadAverage();
            r.measuredUtc = utcNow();
            auto start = std::chrono::steady_clock::now();
            throwIfInterrupted();
            int rc = std::system(cmd.c_str());
            // system() ignores SIGINT while it waits; a child ended by ^C (same process group)
            // or an interrupt of ours stops the sweep, and the caller removes its folder.
            if (rc != -1 && WIFSIGNALED(rc) && (WTERMSIG(rc) == SIGINT || WTERMSIG(rc) == SIGTERM))
                throw Interrupted(WTERMSIG(rc));
            throwIfInterrupted();
            r.processS = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            std::ifstream in(log);
            std::stringstream text;
            text << in.rdbuf();
            std::string out = text.str();
            std::smatch m;
            {
                // "0m0.01s 0m0.00s\n0m5.23s 0m0.41s": the shell's own times, then its children's.
                std::ifstream c(cpu);
                std::string own, children;
                std::getline(c, own);
                std::getline(c, children);
                const std::regex t("([0-9]+)m([0-9.]+)s");
                double sum = 0.0;
                int n = 0;
                for (std::sregex_iterator it(children.begin(), children.end(), t), end; it != end; ++it, ++n)
                    sum += 60.0 * std::stod((*it)[1].str()) + std::stod((*it)[2].str());
                if (n == 2) r.processCpuS = sum;
            }
            if (rc != 0) {
                r.status = "failed (exit " + std::to_string(rc) + ", see " + log.filename().string() + ")";
            } else if (std::regex_search(out, m, frameRe)) {
                r.status = "ok";
                r.firstFrameS = std::stod(m[1].str()) / 1000.0;
                r.setupS = r.processS - r.firstFrameS;
            } else {
                r.status = "no --stats line";
            }
            std::fprintf(stderr, "[bench] cold start: %s %s: first frame %s s, process %s s (%s)\n", backend.c_str(),
                         pipeline.c_str(), fmtSeconds(r.firstFrameS).c_str(), fmtSeconds(r.processS).c_str(),
                         r.status.c_str());
            std::error_code ec;
            std::filesystem::remove_all(cache, ec);
            std::filesystem::remove(exr, ec);
            std::filesystem::remove(cpu, ec);
            rows.push_back(r);
            if (interruptRequested()) throw Error("bench: interrupted");
        }
    }
    return rows;
}

void writeColdStartCsv(const std::vector<ColdStartRow>& rows, const std::filesystem::path& file) {
    std::ofstream f(file);
    f << kCsvHeader << "\n";
    for (const ColdStartRow& r : rows)
        f << csvField(r.label) << "," << r.backend << "," << r.pipeline << "," << csvField(r.status) << ","
          << fmtSeconds(r.firstFrameS) << "," << fmtSeconds(r.setupS) << "," << fmtSeconds(r.processS) << ","
          << fmtSeconds(r.processCpuS) << "," << csvField(r.loadAverage) << "," << csvField(r.measuredUtc) << "," << csvField(r.binary) << "\n";
    if (!f) throw Error("cannot write " + file.string());
}

std::vector<ColdStartRow> readColdStartCsv(const std::filesystem::path& file) {
    std::vector<ColdStartRow> rows;
    std::ifstream f(file);
    if (!f) return rows;
    std::string line;
    std::map<std::string, size_t> col;
    bool header = true;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::vector<std::string> v = splitCsvLine(line);
        if (header) {
            for (size_t i = 0; i < v.size(); ++i) col[v[i]] = i;
            header = false;
            continue;
        }
        auto get = [&](const char* k) -> std::string {
            auto it = col.find(k);
            return it != col.end() && it->second < v.size() ? v[it->second] : std::string();
        };
        ColdStartRow r;
        r.label = get("label");
        r.backend = get("backend");
        r.pipeline = get("pipeline");
        r.status = get("status");
        r.firstFrameS = parseSeconds(get("first_frame_s"));
        r.setupS = parseSeconds(get("setup_s"));
        r.processS = parseSeconds(get("process_s"));
        r.processCpuS = parseSeconds(get("process_cpu_s"));
        r.loadAverage = get("load_average");
        r.measuredUtc = get("measured_utc");
        r.binary = get("binary");
        rows.push_back(r);
    }
    return rows;
}

std::string coldStartMarkdown(const std::vector<ColdStartRow>& rows, const std::vector<ColdStartRow>& baseline,
                              const std::string& baselineSource) {
    std::ostringstream md;
    md << "## Cold start\n\n"
          "First frame of `meldrt render scenes/default.json` (default size) in a child process with an empty "
          "private `MESA_SHADER_CACHE_DIR`, so the frame includes compiling its shaders (lavapipe compiles at the "
          "first dispatch). *first frame*: the `--stats` frame wall time; *setup*: the rest of the child's wall "
          "time (Vulkan start, scene load, renderer construction, EXR write); *process*: the child's whole wall "
          "time; *CPU*: the child's user + system CPU time over all its threads (lavapipe renders on every "
          "core, the compile runs on one), which other work on a shared CPU inflates far less than wall "
          "times. Field caches of MeldRT (`~/.cache/meldrt`) are not cleared. The CPU is shared: see the load "
          "averages in the CSV.\n\n";
    auto find = [](const std::vector<ColdStartRow>& v, const std::string& b, const std::string& p) -> const ColdStartRow* {
        for (const ColdStartRow& r : v)
            if (r.backend == b && r.pipeline == p) return &r;
        return nullptr;
    };
    std::string beforeLabel = baseline.empty() ? "" : baseline.front().label;
    std::string afterLabel = rows.empty() ? "this run" : rows.front().label;
    if (!baseline.empty())
        md << "Before: `" << beforeLabel << "`, read from `" << baselineSource << "` (measured "
           << baseline.front().measuredUtc << " with the same method). After: `" << afterLabel << "`, this run.\n\n";
    auto cell = [](const ColdStartRow* r, double ColdStartRow::*f) -> std::string {
        if (!r) return "–";
        if (r->status != "ok") return r->status;
        std::string v = fmtSeconds(r->*f);
        return v.empty() ? std::string("–") : v;
    };
    if (!baseline.empty()) {
        md << "| backend | pipeline | first frame before (s) | first frame after (s) | setup before (s) | setup after (s) | "
              "process before (s) | process after (s) | CPU before (s) | CPU after (s) |\n"
              "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    } else {
        md << "| backend | pipeline | first frame (s) | setup (s) | process (s) | CPU (s) |\n"
              "| --- | --- | ---: | ---: | ---: | ---: |\n";
    }
    std::vector<std::pair<std::string, std::string>> keys;
    for (const ColdStartRow& r : rows) keys.emplace_back(r.backend, r.pipeline);
    for (const auto& [b, p] : keys) {
        const ColdStartRow* a = find(rows, b, p);
        if (!baseline.empty()) {
            const ColdStartRow* o = find(baseline, b, p);
            md << "| " << b << " | " << p << " | " << cell(o, &ColdStartRow::firstFrameS) << " | "
               << cell(a, &ColdStartRow::firstFrameS) << " | " << cell(o, &ColdStartRow::setupS) << " | "
               << cell(a, &ColdStartRow::setupS) << " | " << cell(o, &ColdStartRow::processS) << " | "
               << cell(a, &ColdStartRow::processS) << " | " << cell(o, &ColdStartRow::processCpuS) << " | "
               << cell(a, &ColdStartRow::processCpuS) << " |\n";
        } else {
            md << "| " << b << " | " << p << " | " << cell(a, &ColdStartRow::firstFrameS) << " | "
               << cell(a, &ColdStartRow::setupS) << " | " << cell(a, &ColdStartRow::processS) << " | "
               << cell(a, &ColdStartRow::processCpuS) << " |\n";
        }
    }
    md << "\n";
    return md.str();
}

} // namespace meldrt::bench
