#!/usr/bin/env python3
"""Regenerates scenes/assets/suzanne.glb from Debian's assimp-testmodels (developer tool).

assimp exports the Blender file in Blender's Z-up frame with the object's staging rotation;
this rewrites the node graph so the monkey is Y-up (glTF convention) and faces +Z:
  assimp export /usr/share/assimp/models/BLEND/Suzanne_248.blend /tmp/suzanne.glb -fglb2
  python3 scripts/make_suzanne_asset.py /tmp/suzanne.glb scenes/assets/suzanne.glb
"""
import json
import struct
import sys


def main(src, dst):
    data = open(src, "rb").read()
    json_len = struct.unpack("<I", data[12:16])[0]
    doc = json.loads(data[20:20 + json_len])
    mesh_nodes = [n for n in doc["nodes"] if "mesh" in n]
    # One root that turns Blender's Z-up into Y-up (rotation of -90 degrees about X).
    doc["nodes"] = [{"name": "root", "matrix": [1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1],
                     "children": list(range(1, len(mesh_nodes) + 1))}]
    for n in mesh_nodes:
        n.pop("matrix", None)
        n.pop("children", None)
        doc["nodes"].append(n)
    doc["scenes"] = [{"nodes": [0]}]
    doc["scene"] = 0
    chunk = json.dumps(doc, separators=(",", ":")).encode()
    chunk += b" " * (-len(chunk) % 4)
    rest = data[20 + json_len:]
    total = 12 + 8 + len(chunk) + len(rest)
    out = struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(chunk), b"JSON") + chunk + rest
    open(dst, "wb").write(out)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
