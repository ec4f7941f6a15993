#!/usr/bin/env python3
"""Smoke test of `meldrt bench`: runs --quick and checks the report's structure (files, CSV
rows for every backend x variant x count x method including missing ones, JSON, REPORT.md
sections, the device line) and that bad options exit with 2. Never looks at timings."""
import csv
import json
import os
import shutil
import subprocess
import sys

meldrt, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
out = os.path.join(work, "report")
failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print("FAIL:", msg, file=sys.stderr)


def run(*args):
    return subprocess.run([meldrt, "bench", *args], capture_output=True, text=True)


METHODS = ["triangle", "sdf-only", "hybrid-a", "hybrid-a-thesis", "hybrid-b", "hybrid-b-full", "hybrid-b-incremental"]
ALWAYS_MEASURED = {"triangle", "sdf-only", "hybrid-a"}


def check_report(folder, counts, variants):
    for f in ["results.csv", "results.json", "REPORT.md"]:
        check(os.path.isfile(os.path.join(folder, f)), f + " missing")
    if failures:
        return
    with open(os.path.join(folder, "results.json")) as f:
        j = json.load(f)
    backends = [d["backend"] for d in j["devices"]]
    check(len(backends) >= 1, "no device in results.json")
    with open(os.path.join(folder, "results.csv")) as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(folder, "results.csv")) as f:
        header = f.readline().strip().split(",")
    for col in ["backend", "variant", "instances", "method", "status", "frame_ms_avg", "frame_ms_min", "frame_ms_max", "frame_ms_median",
                "fps", "wall_ms_avg", "trace_gpu_ms", "brick_update_gpu_ms", "bricks_updated_avg",
                "mem_sdf_initial_kb", "mem_brick_data_kb", "outside_mae", "inside_psnr_db", "thesis_avg_ms",
                "exact_pixels", "exact_hit_mismatch", "exact_other_surface", "exact_z_mae", "exact_normal_deg", "exact_mae", "exact_psnr_db",
                "specks", "speck_surface_pixels", "bricks_slotted_avg", "regions_avg", "region_cpu_ms", "region_pixel_share",
                "region_depth_min", "region_depth_max"]:
        check(col in header, "CSV column %s missing" % col)
    keys = {(r["backend"], r["variant"], int(r["instances"]), r["method"]): r for r in rows}
    check(len(keys) == len(rows), "duplicate CSV rows")
    check(len(rows) == len(j["results"]), "CSV and JSON disagree on the row count")
    for b in backends:
        for v in variants:
            for c in counts:
                for m in METHODS:
                    r = keys.get((b, v, c, m))
                    check(r is not None, "no CSV row for %s %s %d %s" % (b, v, c, m))
                    if r is None:
                        continue
                    check(r["status"] in ("measured", "missing"), "bad status " + r["status"])
                    if m in ALWAYS_MEASURED:
                        check(r["status"] == "measured", "%s not measured" % m)
                    if r["status"] == "missing":
                        # Never faked, never zero: every measured cell says "missing".
                        for col in ["frame_ms_avg", "fps", "mem_sdf_initial_kb", "outside_mae"]:
                            check(r[col] == "missing", "missing row %s %s has %s=%s" % (m, c, col, r[col]))
                    else:
                        # The exact-distance reference covers the same blend region as the other
                        # inside columns.
                        check(r["exact_pixels"] == r["inside_pixels"], "exact_pixels differ from inside_pixels for " + m)
                        if int(r["exact_pixels"]) > 0:
                            check(0.0 <= float(r["exact_hit_mismatch"]) <= 1.0, "bad exact_hit_mismatch for " + m)
                            check(0.0 <= float(r["exact_normal_deg"]) <= 180.0, "bad exact_normal_deg for " + m)
                        # The speck check runs on every method but the triangle pass (its baseline).
                        if m == "triangle":
                            check(r["specks"] == "", "the triangle baseline has a speck count")
                        else:
                            check(r["specks"].isdigit() and int(r["specks"]) <= int(r["speck_surface_pixels"]),
                                  "bad speck count for %s: %s of %s" % (m, r["specks"], r["speck_surface_pixels"]))
                        check(float(r["frame_ms_avg"]) > 0, "non-positive frame time for " + m)
                        check(float(r["frame_ms_min"]) <= float(r["frame_ms_avg"]) <= float(r["frame_ms_max"]),
                              "min <= avg <= max violated for " + m)
                        if m == "hybrid-a" and float(r["regions_avg"]) > 0:
                            # The automatic octree depth stays in its documented range.
                            check(2 <= int(r["region_depth_min"]) <= int(r["region_depth_max"]) <= 5,
                                  "hybrid-a region depths %s-%s" % (r["region_depth_min"], r["region_depth_max"]))
            for c in counts:
                check(os.path.isfile(os.path.join(folder, "masks", "blend_%s_%s_%d.png" % (b, v, c))),
                      "mask PNG missing for %s %s %d" % (b, v, c))
    with open(os.path.join(folder, "REPORT.md")) as f:
        md = f.read()
    for s in ["## Targets", "## Frame Times", "### Per-pass breakdown", "## Memory Consumption", "## Quality",
              "### Blend region against exact distances",
              "| Instance Count | Method | Avg. ms | Min ms | Max ms | FPS", "Device (backend ", "## Plots",
              "appendix 8.1"]:
        check(s in md, "REPORT.md lacks '%s'" % s)
    check(("PASS" in md) or ("MISS" in md) or ("not measurable" in md), "REPORT.md has no target verdicts")
    if any(r["status"] == "missing" for r in rows):
        check("missing" in md, "REPORT.md does not show missing methods")
    leftovers = [n for n in os.listdir(os.path.dirname(folder)) if ".tmp-" in n or ".old-" in n]
    check(not leftovers, "temporary folders left behind: %s" % leftovers)


p = run("--quick", "--out", out)
check(p.returncode == 0, "bench --quick exited %d:\n%s" % (p.returncode, p.stderr))
check("[bench]" in p.stderr, "no progress on stderr")
if p.returncode == 0:
    check_report(out, [2, 4], ["animated", "static"])

# A second run replaces the folder as a whole (no stale files from the first).
if p.returncode == 0:
    open(os.path.join(out, "stale.txt"), "w").close()
    p = run("--quick", "--counts", "2", "--animated-only", "--methods", "triangle,hybrid-b-full", "--out", out)
    check(p.returncode == 0, "second run exited %d:\n%s" % (p.returncode, p.stderr))
    check(not os.path.exists(os.path.join(out, "stale.txt")), "report folder not replaced")

for args in [["--frames", "0"], ["--counts", "2,x"], ["--counts", ""], ["--size", "64"], ["--size", "0x10"],
             ["--backend", "vulkan"], ["--methods", "hybrid-c"], ["--no-such-option"], ["--quick", "--thesis"],
             ["--frames"], ["--static-only", "--animated-only"]]:
    p = run(*args, "--out", os.path.join(work, "bad"))
    check(p.returncode == 2, "bench %s exited %d, expected 2" % (" ".join(args), p.returncode))
    check("error" in p.stderr, "bench %s printed no error" % " ".join(args))
p = run("--quick", "--model", os.path.join(work, "no-such.glb"), "--out", os.path.join(work, "bad"))
check(p.returncode == 2, "missing model exited %d, expected 2" % p.returncode)
check(not os.path.exists(os.path.join(work, "bad")), "a failed run left a report folder")
p = run("--help")
check(p.returncode == 0 and "--quick" in p.stdout, "bench --help")
check("--cold-start" in p.stdout, "bench --help does not describe --cold-start")

# --cold-start with one case (a child render with an empty shader cache): files, CSV row, table.
cold = os.path.join(work, "cold")
baseline = os.path.join(work, "baseline.csv")
with open(baseline, "w") as f:
    f.write("label,backend,pipeline,status,first_frame_s,setup_s,process_s,process_cpu_s,load_average,measured_utc,binary\n")
    f.write("old,compute,triangle,ok,59.00,1.00,60.00,61.00,2.0 2.0 2.0,2026-01-01 00:00:00 UTC,/old/meldrt\n")
p = run("--cold-start", "--backend", "compute", "--pipelines", "triangle", "--baseline", baseline, "--out", cold)
check(p.returncode == 0, "bench --cold-start exited %d:\n%s" % (p.returncode, p.stderr))
if p.returncode == 0:
    for f in ["REPORT.md", "cold_start.csv", os.path.join("cold-start-logs", "compute-triangle.log")]:
        check(os.path.isfile(os.path.join(cold, f)), "cold start: " + f + " missing")
    with open(os.path.join(cold, "cold_start.csv")) as f:
        rows = list(csv.DictReader(f))
    check(len(rows) == 1, "cold start: %d CSV rows, expected 1" % len(rows))
    if rows:
        r = rows[0]
        check(r["backend"] == "compute" and r["pipeline"] == "triangle", "cold start: wrong case " + str(r))
        check(r["status"] == "ok", "cold start: status " + r["status"])
        for k in ["first_frame_s", "setup_s", "process_s", "process_cpu_s"]:
            try:
                float(r[k])
            except ValueError:
                check(False, "cold start: %s is not a number: %r" % (k, r[k]))
    with open(os.path.join(cold, "REPORT.md")) as f:
        md = f.read()
    check("## Cold start" in md, "cold start: REPORT.md has no Cold start section")
    check("first frame before (s)" in md and "59.00" in md, "cold start: baseline not shown beside the run")
for args in [["--cold-start", "--pipelines", "hybrid-c"], ["--cold-start", "--quick"],
             ["--cold-start", "--pipelines", "triangle,triangle"]]:
    p = run(*args, "--out", os.path.join(work, "bad"))
    check(p.returncode == 2, "bench %s exited %d, expected 2" % (" ".join(args), p.returncode))
p = run("--cold-start", "--cold-start-binary", os.path.join(work, "no-such-meldrt"), "--out", os.path.join(work, "bad"))
check(p.returncode == 2, "missing --cold-start-binary exited %d, expected 2" % p.returncode)
check(not os.path.exists(os.path.join(work, "bad")), "a failed cold start left a report folder")

if failures:
    print("%d failure(s)" % len(failures), file=sys.stderr)
    sys.exit(1)
print("bench report OK")
