#!/usr/bin/env python3
"""Hostile-input tests: inputs built to exhaust memory or time, or to catch the program mid-write.

Every case runs `meldrt` as a child with a wall-clock cap and a cap on its resident memory
(polled from /proc; lavapipe reserves a lot of address space, so RLIMIT_AS would be wrong), and
records the child's peak resident memory (ru_maxrss from wait4). A case passes when the exit
code is one it allows, the output matches its pattern, it stayed under both caps, and it left no
file it must not leave (no output after a failure, no temporary ".NAME.tmp-*" beside it).

usage: run_hostile.py MELDRT SOURCE_DIR TMP_DIR [NAME_FILTER]
"""
import base64
import json
import os
import re
import signal
import struct
import subprocess
import sys
import time

MELDRT, SRC, TMP = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
FILTER = sys.argv[4] if len(sys.argv) > 4 else ""
SIZE = ["--size", "48x27"]  # renders that must finish are kept tiny: the point is the input
MB = 1024 * 1024


def write(name, text, mode="w"):
    path = os.path.join(TMP, name)
    with open(path, mode) as f:
        f.write(text)
    return path


def scene(name, instances, objects=None, **extra):
    doc = {"camera": {"position": [0, 1, 3], "target": [0, 0, 0]},
           "objects": objects or {"b": {"type": "hybrid", "primitive": "box"}},
           "instances": instances}
    doc.update(extra)
    return write(name + ".json", json.dumps(doc))


def leftovers(directory):
    return [f for f in os.listdir(directory) if ".tmp-" in f]


class Case:
    def __init__(self, name, args, codes, pattern="", rss_mb=1024, time_s=60, env=None, absent=(), check=None):
        self.name, self.args, self.codes, self.pattern = name, args, codes, pattern
        self.rss_mb, self.time_s, self.env, self.absent, self.check = rss_mb, time_s, env or {}, absent, check


def run(cmd, rss_mb, time_s, env=None, on_poll=None, **popen):
    """Runs cmd; returns (rc, output, peak_rss_mb, seconds, killed_reason)."""
    full_env = dict(os.environ)
    full_env.update(env or {})
    out_path = os.path.join(TMP, "child.log")
    with open(out_path, "w") as log:
        start = time.monotonic()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=full_env, **popen)
        killed = ""
        while True:
            try:
                pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            except ChildProcessError:
                break
            if pid:
                break
            elapsed = time.monotonic() - start
            rss = 0
            try:
                with open(f"/proc/{proc.pid}/status") as f:
                    m = re.search(r"VmRSS:\s+(\d+) kB", f.read())
                    rss = int(m.group(1)) // 1024 if m else 0
            except OSError:
                pass
            if rss > rss_mb and not killed:
                killed = f"resident memory {rss} MB over the cap of {rss_mb} MB"
                proc.kill()
            elif elapsed > time_s and not killed:
                killed = f"still running after {time_s} s"
                proc.kill()
            if on_poll:
                on_poll(proc, elapsed)
            time.sleep(0.01)
        seconds = time.monotonic() - start
    rc = os.waitstatus_to_exitcode(status)
    with open(out_path, errors="replace") as f:
        output = f.read()
    return rc, output, usage.ru_maxrss // 1024, seconds, killed


def cases():
    c = []
    out = os.path.join(TMP, "out.exr")
    render = lambda path, *a: [MELDRT, "render", path, "-o", out, *a]

    # --- bounded parsing: nesting, size, non-files ---
    c.append(Case("200000 nested arrays", render(write("nest_arr.json", "[" * 200000)), {2}, "nested deeper than 64", 200))
    c.append(Case("100000 nested objects", render(write("nest_obj.json", '{"a":' * 100000)), {2}, "nested deeper than 64", 200))
    deep = '{"render": {"background": ' + "[" * 70 + "]" * 70 + "}}"
    c.append(Case("nesting past the limit inside a known field", render(write("nest_field.json", deep)), {2}, "nested deeper", 200))
    big = write("big.json", '{"camera": {"position": [0,1,3], "target": [0,0,0]}' + " " * (65 * MB) + "}")
    c.append(Case("65 MiB scene file", render(big), {2}, "larger than the limit", 300))
    c.append(Case("scene is a directory", render(TMP), {2}, "directory", 200))
    os.symlink("/dev/zero", os.path.join(TMP, "zero.json"))
    c.append(Case("scene is /dev/zero", render(os.path.join(TMP, "zero.json")), {2}, "not a regular file", 200, 20))
    os.mkfifo(os.path.join(TMP, "fifo.json"))
    c.append(Case("scene is a FIFO (must not block)", render(os.path.join(TMP, "fifo.json")), {2}, "not a regular file", 200, 20))
    c.append(Case("empty scene file", render(write("empty.json", "")), {2}, "empty.json.*JSON", 200))
    c.append(Case("binary garbage", render(write("garbage.json", bytes(range(256)) * 64, "wb")), {2}, "garbage.json", 200))
    c.append(Case("number overflowing a double", render(write("inf.json", '{"camera": {"fov_y_deg": 1e999}}')), {2}, "inf.json", 200))
    c.append(Case("10 MB key", render(write("key.json", '{"' + "k" * (10 * MB) + '": 1}')), {2}, "key.json", 400))
    c.append(Case("10^6-element position", render(scene("longvec", [{"object": "b", "position": [0.5] * 10**6}])), {2},
                  r"instances\[0\]\.position", 600))
    c.append(Case("10^6 duplicate keys", render(write("dups.json", "{" + ",".join('"render": {}' for _ in range(10**5)) + "}")),
                  {2}, "duplicate key", 400))

    # --- the issue's table ---
    c.append(Case("scale 1e-7, hybrid-b", render(scene("tiny", [{"object": "b", "scale": 1e-7}]), "--pipeline", "hybrid-b"),
                  {2}, r"instances\[0\]\.scale: must be within", 300))
    c.append(Case("blend.radius 1e4, hybrid-b", render(scene("radius", [{"object": "b"}], blend={"radius": 1e4}), "--pipeline",
                                                       "hybrid-b"), {2}, "blend.radius: .*brick lattice of .* bricks per axis", 300))
    # Boxes 0.85 apart, so that each blends with its neighbours and needs slots: 1 apart, the region
    # test keeps so few bricks (about 12 per box) that the slot buffer runs out only after some
    # 150000 instances, minutes of CPU later.
    many = scene("many", [{"object": "b", "position": [0.85 * (i % 450), 0.0, 0.85 * (i // 450)]} for i in range(200000)])
    c.append(Case("200000 hybrid instances, hybrid-b", render(many, "--pipeline", "hybrid-b", *SIZE), {2},
                  "many.json: instances: Hybrid-B needs more than .* brick slots .*(device-memory budget|maxBufferSize)", 1500, 150))
    objs = {f"o{i}": {"type": "hybrid", "primitive": "box", "sdf": {"resolution": 256}} for i in range(300)}
    c.append(Case("300 objects at sdf.resolution 256, hybrid-b",
                  render(scene("res256", [{"object": f"o{i}", "position": [float(i), 0, 0]} for i in range(300)], objs),
                         "--pipeline", "hybrid-b"), {2}, r"objects\.o0\.sdf\.resolution: building .* field samples", 400))

    near = {"b": {"type": "hybrid", "primitive": "sphere", "sdf": {"resolution": 512}}}
    c.append(Case("two spheres at sdf.resolution 512, hybrid-b (within the sample budget)",
                  render(scene("res512", [{"object": "b"}, {"object": "b", "position": [0.85, 0, 0]}], near), "--pipeline",
                         "hybrid-b", *SIZE), {0}, "wrote", 2500, 150))

    # --- parameters outside float precision ---
    c.append(Case("scale 1e30", render(scene("huge_scale", [{"object": "b", "scale": 1e30}])), {2}, "scale: must be within", 200))
    c.append(Case("scale 1e-30", render(scene("tiny_scale", [{"object": "b", "scale": 1e-30}])), {2}, "scale: must be within", 200))
    c.append(Case("negative scale", render(scene("neg_scale", [{"object": "b", "scale": -1}])), {2}, "scale", 200))
    c.append(Case("position 1e30", render(scene("far", [{"object": "b", "position": [1e30, 0, 0]}])), {2},
                  r"instances\[0\]\.position", 200))

    # --- budgets ---
    c.append(Case("16384x16384 hybrid-a image", render(scene("hugeimg", [{"object": "b"}]), "--pipeline", "hybrid-a", "--size",
                                                       "16384x16384"), {2}, "render: the scene needs .* images", 400))
    default = os.path.join(SRC, "scenes/default.json")
    c.append(Case("device budget of 1 MiB", render(default, *SIZE), {2}, "default.json: .*device-memory budget", 400,
                  env={"MELDRT_DEVICE_MEMORY_LIMIT_MB": "1"}, absent=[out]))
    # Hybrid-B's slots keep only the texel blocks around the surface (about 300 bytes a surface
    # brick): the default scene's bricks fit within 0.6 MiB of its triangles in either scheme.
    # 64 blending monkeys 0.8 apart: at 6 MiB their triangles (and Hybrid-A) fit, and the brick
    # slots of either scheme do not (the selective scheme's stop at instance 53 of 64).
    crowd = json.load(open(default))
    crowd["models"]["suzanne"] = os.path.join(SRC, "scenes/assets/suzanne.glb")
    crowd["instances"] = [{"object": "monkey", "position": [0.8 * (i % 8) - 2.8, -0.09, 0.8 * (i // 8) - 2.8]} for i in range(64)]
    crowd_file = write("crowd.json", json.dumps(crowd))
    for scheme in ("thesis", "selective"):
        c.append(Case(f"device budget hit by Hybrid-B slots, {scheme} scheme",
                      render(crowd_file, "--pipeline", "hybrid-b", "--scheme", scheme, *SIZE), {2},
                      "(brick slots|resources: allocating) .*device-memory budget", 800,
                      env={"MELDRT_DEVICE_MEMORY_LIMIT_MB": "6"}, absent=[out]))
    c.append(Case("the same crowd's triangles fit that budget, hybrid-a", render(crowd_file, "--pipeline", "hybrid-a", *SIZE),
                  {0}, "wrote", 800, env={"MELDRT_DEVICE_MEMORY_LIMIT_MB": "6"}))
    c.append(Case("host limit of 1 MiB", render(default, "--pipeline", "hybrid-a", *SIZE), {2}, "SDF grids.*host-memory limit", 400,
                  env={"MELDRT_HOST_MEMORY_LIMIT_MB": "1"}))
    c.append(Case("bad host-limit variable", render(scene("hostbad", [{"object": "b"}]), *SIZE), {2},
                  "MELDRT_HOST_MEMORY_LIMIT_MB: must be a positive integer", 400, env={"MELDRT_HOST_MEMORY_LIMIT_MB": "lots"}))
    stacked = [{"object": "s"} for _ in range(1000)]
    sphere = {"s": {"type": "hybrid", "primitive": "sphere"}}
    c.append(Case("1000 hybrid instances stacked, radius 1", render(scene("stacked", stacked, sphere, blend={"radius": 1.0}),
                                                                    "--pipeline", "hybrid-a", *SIZE), {2}, "reach the centre", 400))
    c.append(Case("64 stacked instances (the limit), hybrid-a", render(scene("stacked64a", stacked[:64], sphere, blend={"radius": 1.0}),
                                                                      "--pipeline", "hybrid-a", *SIZE), {0}, "wrote", 1500, 120))
    c.append(Case("64 stacked instances (the limit), hybrid-b", render(scene("stacked64b", stacked[:64], sphere, blend={"radius": 1.0}),
                                                                      "--pipeline", "hybrid-b", *SIZE), {0, 2}, "wrote|brick slots", 3000, 120))

    # --- adversarial but valid: exit 0 or a clean 2 ---
    inside = dict(camera={"position": [0, 0, 0], "target": [0, 0, -1]})
    for p in ["sdf-only", "hybrid-a", "hybrid-b"]:
        c.append(Case(f"camera inside a hybrid sphere, {p}", render(scene("inside_" + p, [{"object": "s"}], sphere, **inside),
                                                                  "--pipeline", p, *SIZE), {0}, "wrote", 1500, 120))
        c.append(Case(f"camera inside a hybrid sphere, {p}, compute", render(scene("inside_c_" + p, [{"object": "s"}], sphere, **inside),
                                                                             "--pipeline", p, "--backend", "compute", *SIZE),
                      {0}, "wrote", 1500, 240))
    suz = {"m": {"type": "hybrid", "mesh": "suzanne"}}
    c.append(Case("camera inside Suzanne, hybrid-b",
                  render(write("inside_mesh.json", json.dumps({"camera": {"position": [0, 0, 0], "target": [0, 0, 1]},
                                                               "models": {"suzanne": os.path.join(SRC, "scenes/assets/suzanne.glb")},
                                                               "objects": suz, "instances": [{"object": "m"}]})),
                         "--pipeline", "hybrid-b", *SIZE), {0}, "wrote", 1500, 120))
    for s in [1e-4, 1e4]:
        for p in ["hybrid-a", "hybrid-b"]:
            c.append(Case(f"scale {s:g}, {p}", render(scene(f"scale_{s:g}_{p}", [{"object": "s", "scale": s}], sphere),
                                                     "--pipeline", p, *SIZE), {0, 2}, "wrote|scale|blend.radius", 1500, 120))
    c.append(Case("scales 1e-3 and 1e3 blending, hybrid-b",
                  render(scene("mixed", [{"object": "s", "scale": 1e-3}, {"object": "s", "scale": 1e3}], sphere),
                         "--pipeline", "hybrid-b", *SIZE), {0, 2}, "wrote|error: .*mixed.json", 1500, 120))
    c.append(Case("blend.radius 1e30, hybrid-a", render(scene("rad30", [{"object": "s"}], sphere, blend={"radius": 1e30}),
                                                       "--pipeline", "hybrid-a", *SIZE), {0, 2}, "wrote|rad30.json", 1500, 120))
    c.append(Case("LSE radius 1e-30, sdf-only", render(scene("lse_tiny", [{"object": "s"}, {"object": "s", "position": [0.5, 0, 0]}],
                                                             sphere, blend={"operator": "lse", "radius": 1e-30}),
                                                       "--pipeline", "sdf-only", *SIZE), {0, 2}, "wrote|lse_tiny.json", 1500, 120))
    c.append(Case("animation amplitude 1e6", render(scene("amp", [{"object": "s", "animation": {
        "type": "oscillate", "axis": [1, 0, 0], "amplitude": 1e6, "period_s": 1}}], sphere), "--pipeline", "hybrid-a", "--time", "0.25",
        *SIZE), {0, 2}, "wrote|amp.json", 1500, 120))
    c.append(Case("--time 1e30", render(scene("t30", [{"object": "s"}], sphere), "--time", "1e30", *SIZE), {0, 2}, "wrote|--time",
                  1500, 120))
    c.append(Case("camera position == target", render(scene("degenerate_cam", [{"object": "s"}], sphere,
                                                            camera={"position": [0, 0, 0], "target": [0, 0, 0]})), {2}, "camera", 200))
    c.append(Case("1x1 image, hybrid-b", render(scene("one_px", [{"object": "s"}], sphere), "--pipeline", "hybrid-b", "--size", "1x1"),
                  {0}, "wrote", 1500, 120))
    c.append(Case("4096x1 image, hybrid-a", render(scene("thin", [{"object": "s"}], sphere), "--pipeline", "hybrid-a", "--size",
                                                    "4096x1"), {0}, "wrote", 1500, 120))
    grid = [{"object": "t", "position": [float(i % 316) * 0.02, 0.0, float(i // 316) * 0.02], "scale": 0.01} for i in range(100000)]
    tri = {"t": {"type": "triangle", "mesh": "builtin:box"}}
    c.append(Case("10^5 triangle instances", render(scene("inst1e5", grid, tri), "--pipeline", "triangle", *SIZE), {0}, "wrote",
                  3000, 150))
    hgrid = [{"object": "s", "position": [float(i % 316) * 0.02, 0.0, float(i // 316) * 0.02], "scale": 0.01} for i in range(100000)]
    c.append(Case("10^5 hybrid instances, hybrid-a", render(scene("hinst1e5", hgrid, sphere, blend={"radius": 0.004}),
                                                            "--pipeline", "hybrid-a", *SIZE), {0, 2}, "wrote|hinst1e5.json", 4000, 150))

    # --- glTF graphs ---
    c.append(Case("glTF with a 100000-deep node chain", render(gltf_scene("chain", chain=100000)), {0, 2}, "wrote|chain.gltf", 1500, 120))
    c.append(Case("glTF with 10^5 nodes on one mesh", render(gltf_scene("siblings", siblings=100000)), {0, 2},
                  "wrote|siblings.gltf", 3000, 150))
    c.append(Case("glTF node cycle", render(gltf_scene("cycle", cycle=True)), {2}, "cycle.gltf: nodes", 400))

    # --- outputs ---
    c.append(Case("output path is a directory", [MELDRT, "render", scene("okdir", [{"object": "s"}], sphere), "-o", TMP, *SIZE],
                  {1, 2}, "cannot write|no file name|directory", 1500, 120))
    return c


def gltf_scene(name, chain=0, siblings=0, cycle=False):
    """A .gltf with one triangle and the node graph asked for, and a scene using it."""
    data = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<3H", 0, 1, 2) + b"\0\0"
    uri = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
    if chain:
        nodes = [{"children": [i + 1]} for i in range(chain - 1)] + [{"mesh": 0}]
        roots = [0]
    elif siblings:
        nodes = [{"children": list(range(1, siblings + 1))}] + [{"mesh": 0, "translation": [i * 1e-3, 0, 0]} for i in range(siblings)]
        roots = [0]
    else:
        nodes = [{"children": [1]}, {"children": [0], "mesh": 0}]
        roots = [0]
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": roots}], "nodes": nodes,
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "buffers": [{"byteLength": len(data), "uri": uri}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                         {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]}
    write(name + ".gltf", json.dumps(doc))
    return write(name + ".json", json.dumps({
        "camera": {"position": [0, 0, 2], "target": [0, 0, 0]}, "models": {"m": name + ".gltf"},
        "objects": {"m": {"type": "hybrid", "mesh": "m"}}, "instances": [{"object": "m"}], "pipeline": "hybrid-a",
        "render": {"width": 48, "height": 27}}))


def interrupt_cases():
    """Signals during a render and during its write, and a full disk: never a partial output."""
    results = []
    sc = scene("interrupt", [{"object": "s"}], {"s": {"type": "hybrid", "primitive": "sphere"}})

    def signal_case(name, sig, when_temp, size, scene_file=sc, extra=()):
        d = os.path.join(TMP, "sig_" + name.replace(" ", "_"))
        os.makedirs(d)
        out = os.path.join(d, "out.exr")
        sent = []

        def poll(proc, elapsed):
            if sent:
                return
            temp = leftovers(d)
            if (when_temp and temp) or (not when_temp and elapsed > 2.0):
                proc.send_signal(sig)
                sent.append(elapsed)

        rc, output, rss, secs, killed = run([MELDRT, "render", scene_file, "-o", out, "--size", size, *extra], 3000, 120,
                                            on_poll=poll)
        problems = []
        if killed:
            problems.append(killed)
        if not sent:
            problems.append("never saw the moment to send the signal")
        if rc != -sig and not (rc == 0 and not sent):
            problems.append(f"exit {rc}, want death by signal {sig}")
        if os.path.exists(out):
            problems.append("output file exists after the interrupt")
        if leftovers(d):
            problems.append("temporary files left: " + ", ".join(leftovers(d)))
        results.append((name, problems, rss, secs, 3000, 120))

    # 1920x1080 sdf-only: seconds of rendering after the 2 s mark even with warm caches (960x540
    # once finished at 2.0 s, before the signal).
    signal_case("SIGINT while rendering", signal.SIGINT, False, "1920x1080", os.path.join(SRC, "scenes/default.json"),
                ["--pipeline", "sdf-only"])
    signal_case("SIGTERM while the EXR is written", signal.SIGTERM, True, "3840x2160")
    signal_case("SIGHUP while the EXR is written", signal.SIGHUP, True, "3840x2160")

    # The bench stops at the next frame, removes its temporary folder and exits 128 + signal.
    for sig in (signal.SIGINT, signal.SIGTERM):
        d = os.path.join(TMP, f"bench_{int(sig)}")
        os.makedirs(d)
        out = os.path.join(d, "report")
        sent = []

        def poll(proc, elapsed):
            if not sent and elapsed > 3.0:
                proc.send_signal(sig)
                sent.append(elapsed)

        rc, output, rss, secs, killed = run([MELDRT, "bench", "--quick", "--out", out], 3000, 300, on_poll=poll)
        problems = [killed] if killed else []
        if rc != 128 + sig:
            problems.append(f"exit {rc}, want {128 + sig}: {output.strip()[-300:]}")
        if os.listdir(d):
            problems.append("left behind: " + ", ".join(os.listdir(d)))
        results.append((f"bench --quick, {signal.Signals(sig).name} after 3 s", problems, rss, secs, 3000, 300))

    # Full disk. (A file-size limit, ulimit -f, cannot stand in for it: lavapipe backs device
    # memory with memfd files, so the limit breaks the device itself, not our write.)
    # A real full file system where we may mount one (root, as in CI): a 1 MiB tmpfs.
    d = os.path.join(TMP, "tmpfs")
    os.makedirs(d)
    if os.geteuid() == 0 and subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", d]).returncode == 0:
        try:
            rc, output, rss, secs, killed = run([MELDRT, "render", sc, "-o", os.path.join(d, "out.exr"), "--size", "1920x1080"], 3000, 120)
            problems = [killed] if killed else []
            if rc != 1 or "cannot write" not in output:
                problems.append(f"exit {rc}, want 1 with 'cannot write': {output.strip()[-200:]}")
            if os.listdir(d):
                problems.append("files left: " + ", ".join(os.listdir(d)))
            results.append(("full disk (1 MiB tmpfs)", problems, rss, secs, 3000, 120))
        finally:
            subprocess.run(["umount", d])
    else:
        print("skip: full disk (1 MiB tmpfs): cannot mount here")
    return results


def main():
    os.makedirs(TMP, exist_ok=True)
    subprocess.run(["rm", "-rf", TMP])
    os.makedirs(TMP)
    passed = failed = 0
    print(f"{'case':58} {'exit':>4} {'peak RSS':>9} {'cap':>6} {'time':>7} {'cap':>5}")
    for case in cases():
        if FILTER and FILTER not in case.name:
            continue
        out = case.args[case.args.index("-o") + 1] if "-o" in case.args else None
        if out and os.path.isfile(out):
            os.remove(out)
        rc, output, rss, secs, killed = run(case.args, case.rss_mb, case.time_s, case.env)
        problems = []
        if killed:
            problems.append(killed)
        elif rc not in case.codes:
            problems.append(f"exit {rc}, want one of {sorted(case.codes)}")
        if case.pattern and not re.search(case.pattern, output):
            problems.append(f"output does not match /{case.pattern}/")
        if rc not in (0,) and "error:" not in output and not killed:
            problems.append("no 'meldrt: error:' line")
        for path in case.absent:
            if os.path.exists(path):
                problems.append(f"{path} exists")
        if out and rc != 0 and os.path.isfile(out):
            problems.append("an output file exists after a failed run")
        if leftovers(TMP):
            problems.append("temporary files left: " + ", ".join(leftovers(TMP)))
        print(f"{case.name[:58]:58} {rc:>4} {rss:>6} MB {case.rss_mb:>6} {secs:>6.1f}s {case.time_s:>5}")
        if problems:
            failed += 1
            print("  FAIL: " + "; ".join(problems))
            print("  output: " + output.strip()[-400:].replace("\n", "\n          "))
        else:
            passed += 1
    if not FILTER or "interrupt" in FILTER or "disk" in FILTER:
        for name, problems, rss, secs, rss_cap, time_cap in interrupt_cases():
            print(f"{name[:58]:58} {'':>4} {rss:>6} MB {rss_cap:>6} {secs:>6.1f}s {time_cap:>5}")
            if problems:
                failed += 1
                print("  FAIL: " + "; ".join(problems))
            else:
                passed += 1
    print(f"hostile: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
