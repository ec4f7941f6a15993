#!/usr/bin/env python3
"""Writes the scene, gltf and png seed corpora (see make_corpus.sh, which also makes the EXRs).

Every file is small and generated here, or taken from the repository's own scenes with the model
path replaced by the harness's model.glb / model.gltf (tests/fuzz/fuzz_inputs.h writes those, and
tri.bin, next to each input)."""
import base64
import json
import pathlib
import re
import struct
import sys
import zlib

root = pathlib.Path(sys.argv[1])
out = pathlib.Path(sys.argv[2])


def write(target, name, data):
    if isinstance(data, str):
        data = data.encode()
    (out / target / name).write_bytes(data)


# ---------------------------------------------------------------- scene
def scene_from_repo(path):
    text = path.read_text()
    return re.sub(r'"[^"]*suzanne\.glb"', '"model.glb"', text)


for p in [root / "scenes/default.json", *sorted((root / "tests/image/scenes").glob("*.json"))]:
    write("scene", "repo_" + p.stem + ".json", scene_from_repo(p))

full = {
    "render": {"width": 64, "height": 36, "background": [0.1, 0.2, 0.3]},
    "camera": {"position": [0, 1, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 60},
    "light": {"direction": [0.3, -1, 0.2], "ambient": 0.2, "shadows": False},
    "models": {"tri": "model.glb", "tri2": "model.gltf"},
    "objects": {
        "a": {"type": "hybrid", "mesh": "tri", "sdf": {"resolution": 8}, "color": [1, 0, 0]},
        "b": {"type": "triangle", "mesh": "tri2"},
        "c": {"type": "hybrid", "primitive": "capsule"},
        "d": {"type": "hybrid", "primitive": "torus", "sdf": {"resolution": 16}},
        "e": {"type": "triangle", "mesh": "builtin:box"},
        "f": {"type": "triangle", "mesh": "builtin:sphere"},
    },
    "instances": [
        {"object": "a", "position": [0, 0, 0], "rotation_deg": [10, 20, 30], "scale": 0.5,
         "animation": {"type": "oscillate", "axis": [0, 1, 0], "amplitude": 0.1, "period_s": 2, "phase": 0.5}},
        {"object": "b"}, {"object": "c"}, {"object": "d"}, {"object": "e"}, {"object": "f"},
    ],
    "blend": {"operator": "lse", "radius": 0.05},
    "composition": {"lower": 0.01, "upper": 0.02},
    "pipeline": "hybrid-b",
}
write("scene", "gen_full.json", json.dumps(full, indent=1))
minimal = {"camera": {"position": [0, 0, 2], "target": [0, 0, 0]},
           "objects": {"s": {"type": "hybrid", "primitive": "sphere"}},
           "instances": [{"object": "s"}]}
write("scene", "gen_minimal.json", json.dumps(minimal))
for pipe in ["triangle", "sdf-only", "hybrid-a"]:
    s = dict(minimal, pipeline=pipe)
    write("scene", "gen_pipeline_" + pipe + ".json", json.dumps(s))
bad = dict(minimal, objects={"s": {"type": "hybrid", "primitive": "sphere", "sdf": {"resolution": 64.0}}})
write("scene", "reject_bad_integer.json", json.dumps(bad))
write("scene", "reject_bad_syntax.json", '{"camera": {"position": [0, 0, 2,], "target": [0, 0, 1e999]}}')
write("scene", "gen_unicode.json", '{"camera": {"position": [0, 0, 2], "target": [0, 0, 0]}, '
      '"objects": {"\\u00e9\\ud83d\\ude00": {"type": "triangle", "mesh": "builtin:plane"}}, '
      '"instances": [{"object": "\\u00e9\\ud83d\\ude00"}]}')

# ---------------------------------------------------------------- glTF / GLB
# Buffer layout shared by the seeds: positions (float3 x 4), normals (float3 x 4), indices
# (uint16 x 6, uint8 x 6, uint32 x 6), morph target deltas (float3 x 4).
P = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0.5)]
N = [(0, 0, 1)] * 4
D = [(0, 0, 0.2)] * 4


def f3(vs):
    return b"".join(struct.pack("<3f", *v) for v in vs)


BIN = bytearray()
views = []


def view(data, stride=None):
    global BIN
    while len(BIN) % 4:
        BIN += b"\0"
    v = {"buffer": 0, "byteOffset": len(BIN), "byteLength": len(data)}
    if stride:
        v["byteStride"] = stride
    BIN += data
    views.append(v)
    return len(views) - 1


vp = view(f3(P))
vn = view(f3(N))
vi16 = view(struct.pack("<6H", 0, 1, 2, 2, 1, 3))
vi8 = view(struct.pack("<6B", 0, 1, 2, 2, 1, 3))
vi32 = view(struct.pack("<6I", 0, 1, 2, 2, 1, 3))
vd = view(f3(D))
vinter = view(b"".join(struct.pack("<3f3f", *p, *n) for p, n in zip(P, N)), stride=24)
while len(BIN) % 4:
    BIN += b"\0"

accessors = [
    {"bufferView": vp, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0.5]},
    {"bufferView": vn, "componentType": 5126, "count": 4, "type": "VEC3"},
    {"bufferView": vi16, "componentType": 5123, "count": 6, "type": "SCALAR"},
    {"bufferView": vi8, "componentType": 5121, "count": 6, "type": "SCALAR"},
    {"bufferView": vi32, "componentType": 5125, "count": 6, "type": "SCALAR"},
    {"bufferView": vd, "componentType": 5126, "count": 4, "type": "VEC3"},
    {"bufferView": vinter, "byteOffset": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
    {"bufferView": vinter, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC3"},
]


def model(prims, nodes=None, scenes=None, extra=None, weights=None):
    mesh = {"primitives": prims}
    if weights is not None:
        mesh["weights"] = weights
    m = {
        "asset": {"version": "2.0", "generator": "meldrt make_corpus.py"},
        "scene": 0,
        "scenes": scenes or [{"nodes": [0]}],
        "nodes": nodes or [{"mesh": 0}],
        "meshes": [mesh],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(BIN)}],
    }
    m.update(extra or {})
    return m


def glb(m, bin_bytes=bytes(BIN)):
    j = json.dumps(m, separators=(",", ":")).encode()
    j += b" " * (-len(j) % 4)
    b = bin_bytes + b"\0" * (-len(bin_bytes) % 4)
    body = struct.pack("<II", len(j), 0x4E4F534A) + j + struct.pack("<II", len(b), 0x004E4942) + b
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def gltf(m, uri):
    m = json.loads(json.dumps(m))
    m["buffers"][0]["uri"] = uri
    return json.dumps(m, indent=1)


datauri = "data:application/octet-stream;base64," + base64.b64encode(bytes(BIN)).decode()
tri = [{"attributes": {"POSITION": 0}, "indices": 2}]
write("gltf", "tri_u16.glb", glb(model(tri)))
write("gltf", "tri_datauri.gltf", gltf(model(tri), datauri))
write("gltf", "normals_u8.glb", glb(model([{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 3}])))
write("gltf", "u32_strip.glb", glb(model([{"attributes": {"POSITION": 0}, "indices": 4, "mode": 5}])))
write("gltf", "fan_noindices.glb", glb(model([{"attributes": {"POSITION": 0}, "mode": 6}])))
write("gltf", "interleaved.glb", glb(model([{"attributes": {"POSITION": 6, "NORMAL": 7}, "indices": 2}])))
write("gltf", "lines_and_tris.glb", glb(model([{"attributes": {"POSITION": 0}, "mode": 1},
                                                {"attributes": {"POSITION": 0}, "indices": 2, "mode": 4}])))
write("gltf", "morph.glb", glb(model([{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2,
                                        "targets": [{"POSITION": 5}]}], weights=[0.5])))
nodes = [{"children": [1, 2], "translation": [1, 2, 3], "rotation": [0, 0.7071068, 0, 0.7071068], "scale": [1, -2, 1]},
         {"mesh": 0, "matrix": [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1]},
         {"mesh": 0, "weights": [1.0]}]
write("gltf", "hierarchy.glb", glb(model([{"attributes": {"POSITION": 0}, "indices": 2, "targets": [{"POSITION": 5}]}],
                                         nodes=nodes, scenes=[{"nodes": [0]}, {"nodes": []}])))
write("gltf", "extbuf.gltf", json.dumps({
    "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
    "buffers": [{"byteLength": 42, "uri": "tri.bin"}],
    "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
    "extensionsUsed": ["KHR_materials_unlit"], "extensionsRequired": ["KHR_materials_unlit"],
    "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]}}],
    "extras": {"nested": [[{"a": None}]]}}))
sparse = model(tri)
sparse["accessors"] = json.loads(json.dumps(accessors))
sparse["accessors"][0]["sparse"] = {"count": 1, "indices": {"bufferView": vi16, "componentType": 5123},
                                    "values": {"bufferView": vd}}
write("gltf", "reject_sparse.glb", glb(sparse))
two = model(tri)
two["buffers"] = [{"byteLength": len(BIN)}, {"byteLength": 42, "uri": "tri.bin"}]
two["bufferViews"] = views + [{"buffer": 1, "byteLength": 36}]
two["accessors"] = accessors + [{"bufferView": len(views), "componentType": 5126, "count": 3, "type": "VEC3"}]
two["meshes"][0]["primitives"].append({"attributes": {"POSITION": len(accessors)}})
write("gltf", "two_buffers.glb", glb(two))

# ---------------------------------------------------------------- PNG


def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png(w, h, depth, ctype, rows, extra=b"", interlace=0):
    raw = b"".join(b"\0" + r for r in rows)
    ihdr = struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, interlace)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + extra + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


w, h = 4, 3
write("png", "rgb8.png", png(w, h, 8, 2, [b"".join(bytes((x * 60, y * 100, 128)) for x in range(w)) for y in range(h)]))
write("png", "rgba8_srgb.png", png(w, h, 8, 6, [b"".join(bytes((x * 60, y * 100, 128, x * 80)) for x in range(w)) for y in range(h)],
                                   extra=chunk(b"sRGB", b"\0")))
write("png", "rgb16_gamma.png", png(w, h, 16, 2, [b"".join(struct.pack(">3H", x * 9000, y * 20000, 40000) for x in range(w)) for y in range(h)],
                                    extra=chunk(b"gAMA", struct.pack(">I", 100000))))
write("png", "gray1.png", png(8, 2, 1, 0, [b"\xa5", b"\x5a"]))
write("png", "gray_alpha8.png", png(w, h, 8, 4, [b"".join(bytes((x * 60, 200)) for x in range(w)) for y in range(h)]))
plte = chunk(b"PLTE", bytes((255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255)))
write("png", "palette2_trns.png", png(w, h, 2, 3, [bytes(((x0 << 6) | (1 << 4) | (2 << 2) | 3,)) for x0 in range(h)],
                                      extra=plte + chunk(b"tRNS", b"\xff\x80")))

def adam7(w, h, depth, ctype, pixel):
    # Adam7 passes: (x0, y0, dx, dy); each pass is its own filtered sub-image.
    passes = [(0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)]
    raw = b""
    for x0, y0, dx, dy in passes:
        xs, ys = range(x0, w, dx), range(y0, h, dy)
        if not xs or not ys:
            continue
        for y in ys:
            raw += b"\0" + b"".join(pixel(x, y) for x in xs)
    ihdr = struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, 1)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


write("png", "adam7_rgb8.png", adam7(9, 9, 8, 2, lambda x, y: bytes((x * 25, y * 25, 7))))
