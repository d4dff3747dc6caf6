#!/usr/bin/env python3
"""The hostile-file corpus (issue 26): glTF, GLB and VRM files built the way an attacker builds
them, one or more per attack class, and a manifest that says what loading each must do.

    make_hostile.py OUTDIR

Writes OUTDIR/*.gltf|*.glb|*.vrm, OUTDIR/manifest.json and, for the path attacks, two symlinks
(OUTDIR/embody_hostile_link.bin -> /etc/passwd, OUTDIR/embody_hostile_linkdir -> /etc). Standard
library only, deterministic (the same bytes on every run), a few seconds, about 40 MB in all;
made at build time (tests/CMakeLists.txt), never committed.

manifest.json: {"options": {...}, "files": [entry, ...]}. "options" are the LoadOptions the
server passes for an upload (gltf_loader.hpp's defaults for the rest). Each entry:
  file      the file's name in OUTDIR
  class     the attack class
  expect    "refused" (AvatarLoadError) or "loads" (harmlessly: a skeleton, maybe warnings)
  mentions  what the refusal message must contain (each string), or for "loads" the warnings
  forbids   what the message must not contain (a path attack must not learn a file's size)
  stage     "container" or "prescan": refused by split_gltf_file / prescan_gltf_json alone,
            before anything builds a DOM; "load": by the load after that
  options   LoadOptions fields that replace the server's for this file
  note      what the file is

The numbers "just over the limits" follow the server's options and gltf_loader.hpp's defaults
(DEFAULTS below): change them together.
"""

import base64
import json
import os
import struct
import sys

SERVER = {"max_bytes": 20 << 20, "max_nodes": 5000, "max_accessors": 20000, "max_meshes": 2000}
DEFAULTS = {"max_primitives": 20000, "max_morph_targets": 20000, "max_skins": 2000,
            "max_skin_joints": 65536, "max_buffer_views": 50000, "max_buffers": 1024,
            "max_images": 4096, "max_textures": 4096, "max_samplers": 4096, "max_materials": 4096,
            "max_animations": 4096, "max_animation_channels": 131072, "max_scenes": 256,
            "max_cameras": 1024, "max_json_values": 1000000, "max_extension_values": 200000,
            "max_elements_read": 8000000, "max_json_depth": 64}

FLOAT, UBYTE, USHORT = 5126, 5121, 5123
PATH_FORBIDS = ["File size mismatch", "requestedBytes", "File read error"]

out_dir = None
entries = []


def dumps(j):
    return json.dumps(j, separators=(",", ":"), ensure_ascii=False).encode()


def data_uri(b):
    return "data:application/octet-stream;base64," + base64.b64encode(b).decode()


def write(name, data):
    with open(os.path.join(out_dir, name), "wb") as f:
        f.write(data)


def add(name, data, cls, expect, mentions=(), stage="load", note="", forbids=(), options=None):
    write(name, data)
    e = {"file": name, "class": cls, "expect": expect, "mentions": list(mentions),
         "stage": stage, "note": note}
    if forbids:
        e["forbids"] = list(forbids)
    if options:
        e["options"] = options
    entries.append(e)


def glb(j, bin_bytes=b"", *, length=None, json_length=None, json_type=b"JSON", bin_length=None,
        bin_type=b"BIN\0", extra=b"", raw_json=None):
    """A GLB as exporters write it, with any header field overridden to lie."""
    text = raw_json if raw_json is not None else dumps(j)
    text += b" " * (-len(text) % 4)
    body = struct.pack("<I", len(text) if json_length is None else json_length) + json_type + text
    if bin_bytes is not None and (bin_bytes or bin_length is not None):
        bin_bytes = bin_bytes + b"\0" * (-len(bin_bytes) % 4)
        body += struct.pack("<I", len(bin_bytes) if bin_length is None else bin_length) + bin_type + bin_bytes
    body += extra
    total = 12 + len(body)
    return b"glTF" + struct.pack("<II", 2, total if length is None else length) + body


# The rig every structural attack starts from: Armature > Hips > Spine > Head, one skinned
# four-vertex mesh beside it (the loader tests' rig). Accessors: 0 inverse bind matrices,
# 1 POSITION, 2 JOINTS_0, 3 WEIGHTS_0; bufferViews the same order; one 320-byte buffer.
def rig_bin():
    b = b""
    for y in (1.0, 1.5, 2.0):
        b += struct.pack("<16f", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -y, 0, 1)
    b += struct.pack("<12f", -0.3, 0.9, -0.1, 0.3, 0.9, 0.1, 0.0, 1.6, 0.0, 0.0, 1.8, 0.1)
    b += bytes([0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0])
    b += struct.pack("<16f", 1, 0, 0, 0, 1, 0, 0, 0, 0.5, 0.5, 0, 0, 1, 0, 0, 0)
    return b


RIG_BIN = rig_bin()


def rig(embedded=True, minmax=True):
    j = {
        "asset": {"version": "2.0", "generator": "embody hostile corpus"},
        "scene": 0, "scenes": [{"nodes": [0, 4]}],
        "nodes": [
            {"name": "Armature", "children": [1]},
            {"name": "Hips", "translation": [0, 1, 0], "children": [2]},
            {"name": "Spine", "translation": [0, 0.5, 0], "children": [3]},
            {"name": "Head", "translation": [0, 0.5, 0]},
            {"name": "Body", "mesh": 0, "skin": 0}],
        "skins": [{"joints": [1, 2, 3], "inverseBindMatrices": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 1, "JOINTS_0": 2, "WEIGHTS_0": 3}}]}],
        "buffers": [{"byteLength": 320}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 192},
                        {"buffer": 0, "byteOffset": 192, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 240, "byteLength": 16},
                        {"buffer": 0, "byteOffset": 256, "byteLength": 64}],
        "accessors": [
            {"bufferView": 0, "componentType": FLOAT, "count": 3, "type": "MAT4"},
            {"bufferView": 1, "componentType": FLOAT, "count": 4, "type": "VEC3",
             "min": [-0.3, 0.9, -0.1], "max": [0.3, 1.8, 0.1]},
            {"bufferView": 2, "componentType": UBYTE, "count": 4, "type": "VEC4"},
            {"bufferView": 3, "componentType": FLOAT, "count": 4, "type": "VEC4"}],
    }
    if not minmax:
        del j["accessors"][1]["min"], j["accessors"][1]["max"]
    if embedded:
        j["buffers"][0]["uri"] = data_uri(RIG_BIN)
    return j


def gltf(j):
    return dumps(j)


def with_number(j, path, literal):
    """The rig's JSON with the value at `path` replaced by a number literal as written (JSON
    numbers past 64 bits or with 400 digits do not survive Python's json)."""
    marker = 918273645.5
    o = j
    for k in path[:-1]:
        o = o[k]
    o[path[-1]] = marker
    return dumps(j).replace(b"918273645.5", literal.encode())


def nest(depth, open_, close, inner=b"0"):
    return open_ * depth + inner + close * depth


def deep_json():
    c = "deep_json"
    head = b'{"asset":{"version":"2.0"},"extras":'
    add("deep_arrays_20000.gltf", head + nest(20000, b"[", b"]", b"") + b"}", c, "refused",
        ["nests deeper than 64"], "prescan", "20,000 arrays deep in 40 KB: SIGSEGV in the JSON parser's recursion before")
    add("deep_objects_20000.gltf", head + nest(20000, b'{"a":', b"}", b"1") + b"}", c, "refused",
        ["nests deeper than 64"], "prescan", "20,000 objects deep")
    add("deep_mixed_20000.gltf", head + nest(10000, b'[{"a":', b"}]", b"1") + b"}", c, "refused",
        ["nests deeper than 64"], "prescan", "arrays and objects alternating, 20,000 deep")
    add("deep_unclosed_100000.gltf", head + b"[" * 100000, c, "refused", ["nests deeper than 64"],
        "prescan", "100,000 arrays opened and never closed")
    add("deep_top_level_20000.gltf", b'{"asset":{"version":"2.0"},"nodes":' + nest(20000, b"[", b"]", b"") + b"}",
        c, "refused", ["nests deeper than 64"], "prescan", "deep inside the nodes array itself")
    j = rig()
    j["nodes"][1]["extras"] = 0.5
    text = dumps(j).replace(b"0.5", nest(70, b"[", b"]"), 1)
    add("deep_node_extras_70.gltf", text, c, "refused", ["nests deeper than 64", "nodes[1].extras"],
        "prescan", "70 deep in a node's extras: just past the limit, tinygltf's extras copy recurses")
    j = rig()
    j["nodes"][1]["extras"] = 0.5
    text = dumps(j).replace(b"0.5", nest(50, b'{"k":', b"}"), 1)
    add("deep_node_extras_50.gltf", text, c, "loads", [], "load", "50 deep in extras: within the limit, loads")
    add("deep_glb_20000.glb", glb(None, RIG_BIN, raw_json=dumps(rig(False))[:-1] + b',"extras":' +
                                  nest(20000, b"[", b"]", b"") + b"}"),
        c, "refused", ["nests deeper than 64"], "prescan", "a GLB whose JSON chunk nests 20,000 deep")


def set_path(j, path, value):
    o = j
    for k in path[:-1]:
        o = o[k]
    o[path[-1]] = value
    return j


def huge_numbers():
    c = "huge_numbers"
    rows = [
        # name, path in the rig, literal, mentions, stage, note
        ("count_2p60_weights", ["accessors", 3, "count"], str(2**60),
         ["accessors[3].count is 1152921504606846976", "more than the file's buffers could hold"], "prescan",
         "WEIGHTS count 2^60: 16 * 2^60 wraps to 0 in the range check, the weights loop reads the heap"),
        ("count_2p62_positions", ["accessors", 1, "count"], str(2**62), ["accessors[1].count"], "prescan",
         "POSITION (no min/max) count 2^62: 12 * 2^62 wraps to 0"),
        ("count_2p64_minus_1", ["accessors", 1, "count"], str(2**64 - 1), ["accessors[1].count"], "prescan",
         "count 2^64 - 1: count - 1 times the stride wraps"),
        ("count_2p64", ["accessors", 1, "count"], str(2**64), ["accessors[1].count", "not an integer"],
         "prescan", "count 2^64: past 64 bits the JSON number is a double"),
        ("count_2p53_plus_1", ["accessors", 1, "count"], str(2**53 + 1), ["accessors[1].count"], "prescan",
         "count 2^53 + 1"),
        ("count_2p32", ["accessors", 1, "count"], str(2**32), ["accessors[1].count"], "prescan",
         "count 2^32, more than a 320-byte buffer holds"),
        ("count_negative", ["accessors", 1, "count"], "-1", ["accessors[1].count is -1, negative"], "prescan",
         "count -1"),
        ("count_fraction", ["accessors", 1, "count"], "3.5", ["accessors[1].count is 3.5, not an integer"],
         "prescan", "count 3.5"),
        ("count_float_integer", ["accessors", 1, "count"], "4.0", ["accessors[1].count", "not an integer"],
         "prescan", "count written 4.0 (tinygltf: a required count that is not an integer)"),
        ("count_1e400", ["accessors", 1, "count"], "1e400", ["invalid JSON"], "prescan",
         "a number past the double range"),
        ("count_400_digits", ["accessors", 1, "count"], "9" * 400, ["invalid JSON"], "prescan",
         "an integer of 400 digits"),
        ("accessor_offset_2p64_minus_8", ["accessors", 1, "byteOffset"], str(2**64 - 8),
         ["accessors[1].byteOffset", "over 2^53"], "prescan", "accessor byteOffset 2^64 - 8: the sum wraps"),
        ("accessor_offset_2p63", ["accessors", 3, "byteOffset"], str(2**63),
         ["accessors[3].byteOffset", "over 2^53"], "prescan", "accessor byteOffset 2^63"),
        ("accessor_offset_2p40", ["accessors", 1, "byteOffset"], str(2**40),
         ["accessors[1].byteOffset is 1099511627776, past the end of the file's buffers"], "prescan",
         "accessor byteOffset 2^40, under 2^53 but past every buffer"),
        ("accessor_offset_negative", ["accessors", 1, "byteOffset"], "-12",
         ["accessors[1].byteOffset is -12, negative"], "prescan", "accessor byteOffset -12"),
        ("view_offset_2p64_minus_16", ["bufferViews", 1, "byteOffset"], str(2**64 - 16),
         ["bufferViews[1].byteOffset", "over 2^53"], "prescan",
         "bufferView byteOffset 2^64 - 16 with byteLength 48: offset + length wraps to 32 and reads the 16 heap bytes before the buffer into the bounds"),
        ("view_length_2p64_minus_1", ["bufferViews", 1, "byteLength"], str(2**64 - 1),
         ["bufferViews[1].byteLength", "over 2^53"], "prescan", "bufferView byteLength 2^64 - 1"),
        ("view_length_2p60", ["bufferViews", 3, "byteLength"], str(2**60),
         ["bufferViews[3].byteLength", "over 2^53"], "prescan", "bufferView byteLength 2^60"),
        ("view_offset_2p32", ["bufferViews", 1, "byteOffset"], str(2**32),
         ["bufferViews[1] runs past the end of buffers[0] (needs 4294967344 bytes, has 320)"], "load",
         "bufferView byteOffset 2^32: under 2^53, refused where the skeleton reads it"),
        ("view_offset_2p53", ["bufferViews", 1, "byteOffset"], str(2**53),
         ["bufferViews[1] runs past the end of buffers[0]"], "load", "bufferView byteOffset 2^53 (the largest the pre-scan lets by)"),
        ("view_offset_negative", ["bufferViews", 1, "byteOffset"], "-16",
         ["bufferViews[1].byteOffset is -16, negative"], "prescan", "bufferView byteOffset -16"),
        ("view_offset_fraction", ["bufferViews", 1, "byteOffset"], "0.5",
         ["bufferViews[1].byteOffset is 0.5, not an integer"], "prescan",
         "bufferView byteOffset 0.5 (tinygltf would read it as 0)"),
        ("buffer_length_2p64_minus_1", ["buffers", 0, "byteLength"], str(2**64 - 1),
         ["buffers[0].byteLength", "over 2^53"], "prescan", "buffer byteLength 2^64 - 1"),
        ("buffer_length_negative", ["buffers", 0, "byteLength"], "-320",
         ["buffers[0].byteLength is -320, negative"], "prescan", "buffer byteLength -320"),
        ("index_mesh_2p32", ["nodes", 4, "mesh"], str(2**32),
         ["nodes[4].mesh is 4294967296, not an index"], "prescan",
         "a mesh index tinygltf would truncate to 0"),
        ("index_attribute_negative_2p40", ["meshes", 0, "primitives", 0, "attributes", "POSITION"], str(-2**40),
         ["meshes[0].primitives[0].attributes.POSITION", "not an index"], "prescan",
         "an accessor index of -2^40"),
        ("index_child_2p32_plus_1", ["nodes", 0, "children", 0], str(2**32 + 1),
         ["nodes[0].children[0] is 4294967297, not an index"], "prescan", "a child index tinygltf would truncate to 1"),
        ("index_joint_2p31", ["skins", 0, "joints", 1], str(2**31),
         ["skins[0].joints[1] is 2147483648, not an index"], "prescan", "a joint index just past int"),
        ("index_scene_2p32", ["scene"], str(2**32), ["scene is 4294967296, not an index"], "prescan",
         "the default scene 2^32"),
        ("index_view_fraction", ["accessors", 1, "bufferView"], "1.5",
         ["accessors[1].bufferView is 1.5, not an integer"], "prescan", "a fractional bufferView index"),
    ]
    # Without min/max the loader reads POSITION's elements for the bounds: a wrapped range then
    # reads memory (before: the heap bytes before the buffer became the avatar's bounds).
    reads_positions = {"count_2p62_positions", "accessor_offset_2p64_minus_8", "view_offset_2p64_minus_16"}
    for name, path, literal, mentions, stage, note in rows:
        j = rig(minmax=name not in reads_positions)
        add(name + ".gltf", with_number(j, path, literal), c, "refused", mentions, stage, note)
    j = rig()
    j["accessors"][2]["count"] = j["accessors"][3]["count"] = 918273645.5
    add("count_2p62_joints_and_weights.gltf", dumps(j).replace(b"918273645.5", str(2**62).encode()), c, "refused",
        ["accessors[2].count is 4611686018427387904", "more than the file's buffers could hold"], "prescan",
        "JOINTS and WEIGHTS counts 2^62: 4 * 2^62 and 16 * 2^62 both wrap to 0, the weights loop runs off the heap")


def byte_stride():
    c = "byte_stride"
    rows = [
        ("stride_smaller_than_element", 4, "refused",
         ["bufferViews[1] has a byteStride smaller than its elements"], "load", "stride 4 under VEC3 floats"),
        ("stride_over_252", 256, "refused", ["byteStride"], "load", "stride 256 (tinygltf: at most 252)"),
        ("stride_not_multiple_of_4", 13, "refused", ["byteStride"], "load", "stride 13"),
        ("stride_2p64_minus_4", 2**64 - 4, "refused", ["bufferViews[1].byteStride", "over 2^53"], "prescan",
         "stride 2^64 - 4: stride * (count - 1) wraps"),
        ("stride_negative", -12, "refused", ["bufferViews[1].byteStride is -12, negative"], "prescan", "stride -12"),
        ("stride_252_past_view", 252, "refused",
         ["accessors[1] runs past the end of bufferViews[1] (needs 768 bytes, has 48)"], "load",
         "stride 252: four elements need 768 bytes of a 48-byte view"),
        ("stride_zero", 0, "loads", [], "load", "stride 0: tightly packed, as if absent"),
    ]
    for name, stride, expect, mentions, stage, note in rows:
        add(name + ".gltf", with_number(rig(), ["bufferViews", 1, "byteStride"], str(stride)), c, expect,
            mentions, stage, note)
    j = rig()
    j["bufferViews"][1]["byteStride"] = 12.5
    add("stride_fraction.gltf", dumps(j), c, "refused", ["bufferViews[1].byteStride is 12.5, not an integer"],
        "prescan", "stride 12.5")


def sparse():
    c = "sparse"

    def sparse_rig(count=1, indices_offset=0, values_offset=0, view=True, acc_count=4):
        j = rig()
        acc = j["accessors"][1]
        acc["count"] = acc_count
        acc["sparse"] = {"count": 918273645.5 if count is None else count,
                         "indices": {"bufferView": 2, "byteOffset": indices_offset, "componentType": UBYTE},
                         "values": {"bufferView": 1, "byteOffset": values_offset}}
        if not view:
            del acc["bufferView"]
        return j

    rows = [
        ("sparse_count_2p40", dict(count=2**40), ["accessors[1].sparse.count is 1099511627776, over 2147483647"],
         "prescan", "a sparse count tinygltf keeps in an int"),
        ("sparse_count_2p31", dict(count=2**31), ["accessors[1].sparse.count is 2147483648, over 2147483647"],
         "prescan", "a sparse count just past int"),
        ("sparse_count_negative", dict(count=-1), ["accessors[1].sparse.count is -1, negative"], "prescan",
         "sparse count -1"),
        ("sparse_count_over_count", dict(count=100),
         ["accessors[1].sparse.count is 100, more than the accessor's count (4)"], "prescan",
         "100 sparse values in a 4-element accessor"),
        ("sparse_indices_offset_2p63", dict(indices_offset=2**63),
         ["accessors[1].sparse.indices.byteOffset is 9223372036854775808, over 2147483647"], "prescan",
         "sparse indices byteOffset 2^63"),
        ("sparse_values_offset_negative", dict(values_offset=-4),
         ["accessors[1].sparse.values.byteOffset is -4, negative"], "prescan", "sparse values byteOffset -4"),
        ("sparse_no_view_count_2p60", dict(view=False, acc_count=2**60),
         ["accessors[1].count is 1152921504606846976, more than any mesh can index"], "prescan",
         "a sparse accessor without a bufferView (all zeros but the sparse values) of 2^60 elements"),
    ]
    for name, kw, mentions, stage, note in rows:
        add(name + ".gltf", dumps(sparse_rig(**kw)), c, "refused", mentions, stage, note)
    add("sparse_valid.gltf", dumps(sparse_rig()), c, "loads", [], "load",
        "one sparse value inside its views: loads (the loader never applies sparse values)")
    j = sparse_rig()
    j["accessors"][1]["sparse"]["indices"]["bufferView"] = 2**32
    add("sparse_indices_view_2p32.gltf", dumps(j), c, "refused",
        ["accessors[1].sparse.indices.bufferView is 4294967296, not an index"], "prescan",
        "a sparse indices bufferView tinygltf would truncate to 0")


def glb_chunks():
    c = "glb_chunks"
    j = rig(False)
    good = glb(j, RIG_BIN)
    n = len(good)
    json_len = struct.unpack("<I", good[12:16])[0]
    json_end = 20 + json_len
    add("glb_valid.glb", good, c, "loads", [], "load", "the rig as a well-formed GLB")
    add("glb_length_over_file.glb", glb(j, RIG_BIN, length=n + 1000), c, "refused",
        ["truncated GLB: the header says %d bytes, the file has %d" % (n + 1000, n)], "container",
        "the header's length 1000 bytes past the file")
    add("glb_length_2p32_minus_1.glb", glb(j, RIG_BIN, length=2**32 - 1), c, "refused", ["truncated GLB"],
        "container", "the header's length 2^32 - 1")
    add("glb_length_16.glb", glb(j, RIG_BIN, length=16), c, "refused",
        ["truncated GLB: the header says 16 bytes"], "container", "a length too short for the JSON chunk's header")
    add("glb_header_only.glb", b"glTF" + struct.pack("<II", 2, 12), c, "refused",
        ["truncated GLB: the header says 12 bytes"], "container", "a 12-byte GLB")
    add("glb_7_bytes.glb", b"glTF\x02\x00\x00", c, "refused", ["truncated GLB: 7 bytes"], "container",
        "seven bytes")
    add("glb_json_length_huge.glb", glb(j, RIG_BIN, json_length=0xFFFFFFF0), c, "refused",
        ["the JSON chunk's 4294967280 bytes run past"], "container", "a JSON chunk of 2^32 - 16 bytes")
    add("glb_json_length_wraps_32.glb", glb(j, RIG_BIN, json_length=0xFFFFFFEC), c, "refused",
        ["the JSON chunk's 4294967276 bytes run past"], "container",
        "20 + the JSON chunk's length is 2^32: 0 in 32-bit arithmetic")
    add("glb_json_length_zero.glb", glb(j, RIG_BIN, json_length=0), c, "refused",
        ["the JSON chunk is empty"], "container", "a JSON chunk of 0 bytes")
    add("glb_first_chunk_bin.glb", glb(j, RIG_BIN, json_type=b"BIN\0"), c, "refused",
        ["the first chunk is not JSON"], "container", "the JSON chunk's type says BIN")
    jj = rig(False)
    jj["buffers"][0]["byteLength"] = 328
    add("glb_bin_chunk_8_past_end.glb", glb(jj, RIG_BIN, bin_length=328), c, "refused",
        ["the chunk after the JSON chunk says 328 bytes, 320 are left"], "container",
        "BIN chunk length 8 bytes past the file, buffer 0 as long: tinygltf 2.7 checks the chunk without its 8-byte header and copies 8 bytes from past the end of the file")
    add("glb_bin_chunk_huge.glb", glb(j, RIG_BIN, bin_length=0xFFFFFFFC), c, "refused",
        ["the chunk after the JSON chunk says 4294967292 bytes"], "container", "a BIN chunk of 2^32 - 4 bytes")
    wrap = (2**32 - (json_end + 8) + 16) % 2**32
    add("glb_bin_length_wraps_32.glb", glb(j, RIG_BIN, bin_length=wrap), c, "refused",
        ["the chunk after the JSON chunk says %d bytes" % wrap], "container",
        "offset + 8 + the BIN chunk's length is 2^32 + 16: 16 in 32-bit arithmetic")
    text = dumps(j)
    text += b" " * (-len(text) % 4)
    stray = b"glTF" + struct.pack("<II", 2, 20 + len(text) + 4) + struct.pack("<I", len(text)) + b"JSON" + text + b"\0\0\0\0"
    add("glb_stray_4_bytes.glb", stray, c, "refused", ["4 bytes after the JSON chunk"], "container",
        "four bytes after the JSON chunk, too few for a chunk")
    add("glb_second_chunk_unknown.glb", glb(j, RIG_BIN, bin_type=b"XYZ\0"), c, "refused", ["chunk1"], "load",
        "the second chunk is neither BIN nor past BIN: tinygltf refuses it")
    add("glb_trailing_bytes.glb", glb(j, RIG_BIN) + b"\xff" * 100, c, "loads", [], "load",
        "100 bytes after the header's length: ignored")
    add("glb_extra_chunk_after_bin.glb", glb(j, RIG_BIN, extra=struct.pack("<I", 8) + b"XTRA" + b"\0" * 8), c,
        "loads", [], "load", "an unknown chunk after BIN, as the spec allows")
    jj = rig(False)
    jj["buffers"][0]["byteLength"] = 100000
    add("glb_buffer_longer_than_chunk.glb", glb(jj, RIG_BIN), c, "loads",
        ["buffers[0].byteLength is 100000 but the BIN chunk holds 320 bytes"], "load",
        "buffer 0 declares more than the chunk: buffer 0 is the chunk (a warning)")
    jj = rig(False)
    chunk = RIG_BIN + b"\0" * (65536 - len(RIG_BIN))
    jj["buffers"] = [{"byteLength": 65536} for _ in range(400)]
    add("glb_400_buffers_without_uri.glb", glb(jj, chunk), c, "refused",
        ["bytes with its external buffers and decoded data: URIs, over the limit of 20971520"], "load",
        "400 buffers without a uri: each a copy of the 64 KB BIN chunk in tinygltf 2.7 (26 MB; the loader now stubs such placeholders, and counts them still)")
    jj = rig(False)
    jj["buffers"].append({"byteLength": 1, "uri": "/etc/passwd"})
    add("glb_buffer_uri_etc_passwd.glb", glb(jj, RIG_BIN), c, "refused",
        ["missing buffer: buffers[1].uri \"/etc/passwd\" is an absolute path"], "load",
        "a GLB whose second buffer is /etc/passwd", forbids=PATH_FORBIDS)


def images():
    c = "images"
    j = rig()
    j["bufferViews"].append({"buffer": 0, "byteOffset": 300, "byteLength": 1000})
    j["images"] = [{"bufferView": 4, "mimeType": "image/png"}]
    add("image_view_past_end.gltf", dumps(j), c, "loads",
        ["images[0].bufferView: bufferViews[4] runs past the end of buffers[0]"], "load",
        "an image's bufferView 980 bytes past its buffer: tinygltf would hand out a pointer past it; a stand-in and a warning")
    j = rig()
    j["bufferViews"].append({"buffer": 0, "byteOffset": 2**40, "byteLength": 16})
    j["images"] = [{"bufferView": 4, "mimeType": "image/png"}]
    add("image_view_offset_2p40.gltf", dumps(j), c, "loads", ["images[0].bufferView"], "load",
        "an image's bufferView at 2^40: a stand-in and a warning")
    j = rig()
    j["bufferViews"].append({"buffer": 0, "byteLength": 16})
    j["images"] = [{"bufferView": 4, "mimeType": "image/png"}]
    add("image_view_offset_2p64_minus_1.gltf", with_number(j, ["bufferViews", 4, "byteOffset"], str(2**64 - 1)), c,
        "refused", ["bufferViews[4].byteOffset", "over 2^53"], "prescan", "an image's bufferView at 2^64 - 1")
    j = rig()
    j["bufferViews"].append({"buffer": 0, "byteOffset": 0, "byteLength": 16})
    j["images"] = [{"bufferView": 4, "mimeType": "image/png", "width": 2147483647, "height": 2147483647,
                    "extras": {"width": 10**12, "height": 10**12, "depth": 10**12}}]
    add("image_huge_dimensions.gltf", dumps(j), c, "loads", [], "load",
        "an image that says it is 2^31 - 1 pixels square (and 10^12 in its extras): never decoded")
    j = rig()
    j["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(bytes(range(256)) * 2500).decode()}]
    add("image_data_uri_850k.gltf", dumps(j), c, "refused", ["decoded data: URIs, over the limit of 1000000"],
        "load", "an 850 KB data: URI image under a 1 MB limit: its 640 KB decoded count too",
        options={"max_bytes": 1000000})
    j = rig()
    j["images"] = [{"uri": "data:image/png;base64,!!!!not base64!!!!"}]
    add("image_data_uri_undecodable.gltf", dumps(j), c, "loads",
        ["images[0].uri is a data: URI that does not decode"], "load", "an image data: URI that does not decode: a warning")
    j = rig()
    j["images"] = [{"uri": "data:image/webp;base64,AAAA"}]
    add("image_data_uri_webp.gltf", dumps(j), c, "loads", ["image[0]"], "load",
        "a data: URI tinygltf does not know (webp): it looks for a file of that name, which it cannot see")
    j = rig()
    j["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@@"
    add("buffer_data_uri_undecodable.gltf", dumps(j), c, "refused", ["Failed to decode"], "load",
        "a buffer data: URI that does not decode")
    j = rig()
    j["buffers"][0]["uri"] = data_uri(RIG_BIN[:300])
    add("buffer_data_uri_short.gltf", dumps(j), c, "refused", ["Failed to decode"], "load",
        "a buffer data: URI 20 bytes shorter than its byteLength")
    j = rig()
    j["buffers"].append({"byteLength": 1200000, "uri": data_uri(bytes(1200000))})
    add("buffer_data_uri_1m6.gltf", dumps(j), c, "refused", ["decoded data: URIs, over the limit of 2000000"], "load",
        "a 1.6 MB data: URI buffer under a 2 MB limit", options={"max_bytes": 2000000})


def paths():
    c = "paths"
    buffer_uris = [
        ("buffer_uri_etc_passwd", "/etc/passwd", "is an absolute path"),
        ("buffer_uri_dotdot", "../../../../../../../../etc/passwd", "leaves the folder of the .gltf"),
        ("buffer_uri_file_url", "file:///etc/passwd", "is a URL"),
        ("buffer_uri_percent_dots", "%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "leaves the folder"),
        ("buffer_uri_percent_slashes", "..%2f..%2f..%2f..%2f..%2f..%2fetc%2fpasswd", "leaves the folder"),
        ("buffer_uri_percent_absolute", "%2fetc%2fpasswd", "is an absolute path"),
        ("buffer_uri_backslashes", "..\\..\\..\\..\\..\\..\\etc\\passwd", "leaves the folder"),
        ("buffer_uri_inner_dotdot", "sub/../../../../../../etc/passwd", "leaves the folder"),
        ("buffer_uri_proc_self_environ", "/proc/self/environ", "is an absolute path"),
        ("buffer_uri_dev_zero", "/dev/zero", "is an absolute path"),
        ("buffer_uri_nul", "embody_hostile_cwd.bin%00.png", "holds a NUL byte"),
        ("buffer_uri_windows_drive", "C:\\Windows\\win.ini", "is a URL"),
        ("buffer_uri_http", "http://169.254.169.254/latest/meta-data/", "is a URL"),
        ("buffer_uri_cwd_name", "embody_hostile_cwd.bin", "missing buffer"),
        ("buffer_uri_symlink_out", "embody_hostile_link.bin", "missing buffer"),
        ("buffer_uri_symlink_dir_out", "embody_hostile_linkdir/passwd", "missing buffer"),
        ("buffer_uri_1mb", "a" * 1000000, "missing buffer"),
    ]
    for name, uri, says in buffer_uris:
        j = rig()
        j["buffers"][0]["uri"] = uri
        mentions = ["missing buffer: buffers[0].uri", says]
        if name == "buffer_uri_1mb":
            mentions = ["missing buffer: buffers[0].uri"]
        add(name + ".gltf", dumps(j), c, "refused", mentions, "load",
            "buffers[0].uri %s: no file is opened (before: tinygltf read it, and the message said whether it exists and how large it is)"
            % (uri if len(uri) < 80 else uri[:20] + "..."), forbids=PATH_FORBIDS)
    for name, uri in [("image_uri_etc_passwd", "/etc/passwd"), ("image_uri_dotdot", "../../../../../../etc/passwd"),
                      ("image_uri_file_url", "file:///etc/shadow"), ("image_uri_symlink_out", "embody_hostile_link.bin"),
                      ("image_uri_cwd_name", "embody_hostile_cwd.bin")]:
        j = rig()
        j["images"] = [{"uri": uri}]
        add(name + ".gltf", dumps(j), c, "loads", ["image[0]"], "load",
            "images[0].uri %s: never looked at (a missing image is a warning)" % uri)
    for name, target in [("embody_hostile_link.bin", "/etc/passwd"), ("embody_hostile_linkdir", "/etc")]:
        link = os.path.join(out_dir, name)
        if os.path.lexists(link):
            os.remove(link)
        os.symlink(target, link)


def flat(prefix, item, n, suffix=b"]}"):
    return prefix + b",".join([item] * n) + suffix


def many():
    c = "many"
    head = b'{"asset":{"version":"2.0"},'
    add("nodes_5001.gltf", flat(head + b'"nodes":[', b"{}", 5001), c, "refused",
        ["5001 nodes, over the limit of 5000"], "prescan", "one node over the server's limit")
    add("nodes_300000.gltf", flat(head + b'"nodes":[', b"{}", 300000), c, "refused",
        ["300000 nodes, over the limit of 5000"], "prescan",
        "300,000 empty nodes in 0.9 MB: 10 MB -> 270 MB resident before, as tinygltf built them all before the limit")
    add("accessors_20001.gltf", flat(head + b'"accessors":[', b'{"componentType":5126,"count":1,"type":"SCALAR"}', 20001),
        c, "refused", ["20001 accessors, over the limit of 20000"], "prescan", "one accessor over the server's limit")
    add("meshes_2001.gltf", flat(head + b'"meshes":[', b'{"primitives":[{"attributes":{}}]}', 2001), c, "refused",
        ["2001 meshes, over the limit of 2000"], "prescan", "one mesh over the server's limit")
    n = DEFAULTS["max_primitives"] + 1
    add("primitives_%d.gltf" % n, flat(head + b'"meshes":[{"primitives":[', b'{"attributes":{}}', n, b"]}]}"), c,
        "refused", ["%d mesh primitives, over the limit of %d" % (n, n - 1)], "prescan", "one primitive over the limit")
    n = DEFAULTS["max_morph_targets"] + 1
    add("morph_targets_%d.gltf" % n,
        flat(head + b'"meshes":[{"primitives":[{"attributes":{},"targets":[', b"{}", n, b"]}]}]}"), c, "refused",
        ["%d morph targets, over the limit of %d" % (n, n - 1)], "prescan", "one morph target over the limit")
    n = DEFAULTS["max_skins"] + 1
    add("skins_%d.gltf" % n, flat(head + b'"nodes":[{}],"skins":[', b'{"joints":[0]}', n), c, "refused",
        ["%d skins, over the limit of %d" % (n, n - 1)], "prescan", "one skin over the limit")
    add("skin_joints_100000.gltf", flat(head + b'"nodes":[{}],"skins":[{"joints":[', b"0", 100000, b"]}]}"), c,
        "refused", ["100000 skin joints, over the limit of 65536"], "prescan", "a skin of 100,000 joints")
    add("scenes_100000.gltf", flat(head + b'"scenes":[', b"{}", 100000), c, "refused",
        ["100000 scenes, over the limit of 256"], "prescan", "100,000 scenes")
    n = DEFAULTS["max_buffer_views"] + 1
    add("buffer_views_%d.gltf" % n, flat(head + b'"bufferViews":[', b'{"buffer":0,"byteLength":1}', n), c, "refused",
        ["%d bufferViews, over the limit of %d" % (n, n - 1)], "prescan", "one bufferView over the limit")
    n = DEFAULTS["max_buffers"] + 1
    add("buffers_%d.gltf" % n,
        flat(head + b'"buffers":[', b'{"byteLength":1,"uri":"data:application/octet-stream;base64,AA=="}', n), c,
        "refused", ["%d buffers, over the limit of %d" % (n, n - 1)], "prescan", "one buffer over the limit")
    for key, item, limit in [("images", b'{"uri":"x.png"}', "max_images"), ("materials", b"{}", "max_materials"),
                             ("textures", b"{}", "max_textures"), ("samplers", b"{}", "max_samplers"),
                             ("animations", b'{"channels":[],"samplers":[]}', "max_animations"),
                             ("cameras", b'{"type":"perspective","perspective":{"yfov":1,"znear":0.1}}', "max_cameras")]:
        n = DEFAULTS[limit] + 1
        add("%s_%d.gltf" % (key, n), flat(head + b'"' + key.encode() + b'":[', item, n), c, "refused",
            ["%d %s, over the limit of %d" % (n, key, n - 1)], "prescan", "one of %s over the limit" % key)
    n = DEFAULTS["max_animation_channels"] + 1
    add("animation_channels_%d.gltf" % n, flat(head + b'"animations":[{"samplers":[],"channels":[', b"{}", n, b"]}]}"),
        c, "refused", ["%d animation channels and samplers, over the limit of %d" % (n, n - 1)], "prescan",
        "one animation channel over the limit")
    n = DEFAULTS["max_json_values"] + 1
    add("json_values_%d.gltf" % n, flat(head + b'"padding":[', b"0", n), c, "refused",
        ["the JSON holds more than %d values" % (n - 1)], "prescan",
        "a million numbers in a member no one reads: nlohmann's DOM takes 16+ bytes each")
    n = DEFAULTS["max_extension_values"] + 1
    add("extension_values_%d.gltf" % n, flat(head + b'"extras":[', b"0", n), c, "refused",
        ["extras and extensions hold more than %d values" % (n - 1)], "prescan",
        "200,000 values in extras: tinygltf copies each into a Value of 100+ bytes")
    j = rig()
    j["asset"]["generator"] = "x" * 200000
    add("json_text_200k.gltf", dumps(j), c, "refused", ["the JSON text is", "over the limit of 100000"], "prescan",
        "200 KB of JSON under a 100 KB limit", options={"max_json_bytes": 100000})


def shared_mesh():
    c = "work"
    # 1000 skinned nodes sharing one mesh of 100 primitives, 500 vertices each (1.6 MB): before,
    # the weights and the bounds were read again for every node (62 s for the 5.6 MB file).
    prims, verts = 100, 500
    bin_ = b""
    views, accessors, primitives = [], [], []
    for p in range(prims):
        pos = b"".join(struct.pack("<3f", (v % 10) * 0.01 + p * 0.001, 1.0 + v * 0.001, 0.0) for v in range(verts))
        joints = b"".join(bytes([(v + p) % 10, 0, 0, 0]) for v in range(verts))
        weights = struct.pack("<4f", 1, 0, 0, 0) * verts
        for data, ctype, typ in ((pos, FLOAT, "VEC3"), (joints, UBYTE, "VEC4"), (weights, FLOAT, "VEC4")):
            views.append({"buffer": 0, "byteOffset": len(bin_), "byteLength": len(data)})
            accessors.append({"bufferView": len(views) - 1, "componentType": ctype, "count": verts, "type": typ})
            bin_ += data
        primitives.append({"attributes": {"POSITION": 3 * p, "JOINTS_0": 3 * p + 1, "WEIGHTS_0": 3 * p + 2}})
    joints_nodes = [{"name": "j%d" % i, "translation": [0, 0.1, 0], "children": [i + 1]} for i in range(9)]
    joints_nodes.append({"name": "j9"})
    mesh_nodes = [{"name": "m%d" % i, "mesh": 0, "skin": 0} for i in range(1000)]

    def shared(skins_per_node):
        j = {"asset": {"version": "2.0"}, "scene": 0,
             "scenes": [{"nodes": [0] + list(range(10, 1010))}],
             "nodes": joints_nodes + [dict(n) for n in mesh_nodes],
             "skins": [{"joints": list(range(10))}],
             "meshes": [{"primitives": primitives}],
             "buffers": [{"byteLength": len(bin_)}], "bufferViews": views, "accessors": accessors}
        if skins_per_node:
            j["skins"] = [{"joints": list(range(10))} for _ in range(1000)]
            for i, n in enumerate(j["nodes"][10:]):
                n["skin"] = i
        return j

    add("shared_mesh_1000_nodes.glb", glb(shared(False), bin_), c, "loads", [], "load",
        "1000 skinned nodes sharing a mesh of 100 primitives: each accessor is read once")
    add("shared_mesh_1000_skins.glb", glb(shared(True), bin_), c, "loads", [], "load",
        "the same with a skin per node: each (skin, accessor pair) mapped once, from the pair's joints")

    # 2000 primitives, each its own JOINTS/WEIGHTS accessors of 65,536 elements over the same two
    # 256 KB views: 131 million elements, 16 times the budget, in 1 MB.
    count = 65536
    bin_ = b"".join(bytes([v % 4, 0, 0, 0]) for v in range(count)) + bytes([255, 0, 0, 0]) * count
    accessors, primitives = [], []
    for p in range(2000):
        accessors.append({"bufferView": 0, "componentType": UBYTE, "count": count, "type": "VEC4"})
        accessors.append({"bufferView": 1, "componentType": UBYTE, "normalized": True, "count": count, "type": "VEC4"})
        primitives.append({"attributes": {"JOINTS_0": 2 * p, "WEIGHTS_0": 2 * p + 1}})
    j = {"asset": {"version": "2.0"}, "nodes": [{"children": [1]}, {}, {"mesh": 0, "skin": 0}],
         "skins": [{"joints": [0, 1, 0, 1]}], "meshes": [{"primitives": primitives}],
         "buffers": [{"byteLength": len(bin_)}],
         "bufferViews": [{"buffer": 0, "byteLength": 4 * count}, {"buffer": 0, "byteOffset": 4 * count, "byteLength": 4 * count}],
         "accessors": accessors}
    add("work_elements_131m.glb", glb(j, bin_), c, "refused", ["accessor elements to be read, the limit"], "load",
        "4000 accessors of 65,536 elements over the same two views: 131 million elements to read")

    # 4000 nodes on one mesh of 10,000 primitives that all share one POSITION: 40 million visits.
    j = {"asset": {"version": "2.0"}, "nodes": [{"mesh": 0} for _ in range(4000)],
         "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}] * 10000}],
         "accessors": [{"componentType": FLOAT, "count": 1, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]}]}
    add("work_visits_40m.gltf", dumps(j), c, "refused", ["accessor elements to be read, the limit"], "load",
        "4000 nodes x 10,000 primitives: 40 million primitive visits for one accessor")


def node_tree():
    c = "node_tree"
    head = b'{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":['

    def chain(n, close_cycle=False):
        items = [b'{"children":[%d]}' % (i + 1) for i in range(n - 1)]
        items.append(b'{"children":[0]}' if close_cycle else b"{}")
        return head + b",".join(items) + b"]}"

    add("chain_5000.gltf", chain(5000), c, "loads", [], "load", "a 5000-node chain (the server's node limit)")
    add("chain_20000.gltf", chain(20000), c, "refused", ["20000 nodes, over the limit of 5000"], "prescan",
        "a 20,000-node chain: over the server's limit (loads under the defaults)")
    add("cycle_5000.gltf", chain(5000, True), c, "refused", ["cycle in the node tree through nodes[0]"], "load",
        "a 5000-node loop")
    add("cycle_2.gltf", head + b'{"children":[1]},{"children":[0]}]}', c, "refused", ["cycle in the node tree"], "load",
        "two nodes, each the other's child")
    add("self_child.gltf", head + b'{"children":[0]}]}', c, "refused", ["nodes[0] is its own child"], "load",
        "a node that is its own child")
    add("two_parents.gltf", head + b'{"children":[2]},{"children":[2]},{}]}', c, "refused",
        ["nodes[2] has two parents"], "load", "a node with two parents")
    levels = 20
    items = [b'{"children":[' + b",".join([b"%d" % (i + 1)] * 20) + b"]}" for i in range(levels)] + [b"{}"]
    add("duplicate_children_20x20.gltf", head + b",".join(items) + b"]}", c, "refused",
        ["nodes[0].children names nodes[1] twice"], "load",
        "each of 20 nodes lists the next 20 times: 20^20 visits of every walk down the tree before (a hang)")
    add("children_out_of_range.gltf", head + b'{"children":[99999]}]}', c, "refused",
        ["nodes[0].children names nodes[99999], which does not exist"], "load", "a child that does not exist")
    j = rig()
    j["scenes"][0]["nodes"] = [0] * 1000 + [4]
    add("scene_roots_repeated.gltf", dumps(j), c, "loads", ["more than once"], "load",
        "a scene that lists its root 1000 times: taken once, a warning")


def strings():
    c = "strings"
    j = rig()
    j["nodes"][1]["name"] = "Hips" + "A" * (4 << 20)
    add("node_name_4mb.gltf", dumps(j), c, "loads", ["node names over 128 bytes were cut"], "load",
        "a 4 MB node name: cut to 128 bytes")
    j = rig()
    j["nodes"][1]["extras"] = {"k" * (2 << 20): 1}
    add("extras_key_2mb.gltf", dumps(j), c, "loads", [], "load", "a 2 MB key in extras")
    j = rig()
    j["accessors"][1]["type"] = "X" * (1 << 20)
    add("accessor_type_1mb.gltf", dumps(j), c, "refused", ["Unsupported `type`", "characters)"], "load",
        "a 1 MB accessor type, which tinygltf quotes: the message keeps 60 characters")
    add("string_unterminated_1mb.gltf", b'{"asset":{"version":"2.0"},"x":"' + b"a" * (1 << 20), c, "refused",
        ["invalid JSON"], "prescan", "a 1 MB string that never ends (the parser quotes it)")
    add("invalid_utf8.gltf", b'{"asset":{"version":"2.0"},"nodes":[{"name":"\xff\xfe"}]}', c, "refused",
        ["invalid JSON"], "prescan", "bytes that are not UTF-8")
    add("nul_in_json.gltf", b'{"asset":{"version":"2.0"},\0"nodes":[]}', c, "refused", ["invalid JSON"], "prescan",
        "a NUL byte between members")
    add("trailing_garbage.gltf", b'{"asset":{"version":"2.0"}} {"more":1}', c, "refused", ["invalid JSON"],
        "prescan", "a second value after the object")
    add("root_array.gltf", b"[1,2,3]", c, "refused", ["not a glTF file"], "container", "a JSON array")
    add("no_asset.gltf", b'{"scenes":[]}', c, "refused", ["asset"], "load", "no asset")
    dup = dumps(rig())[:-1] + b',"nodes":[{},{},{}]}'
    add("duplicate_nodes_member.gltf", dup, c, "refused", ['the JSON has two "nodes" members'], "prescan",
        "two \"nodes\" members (a DOM keeps the last, a count of the first would lie)")


def vrm():
    c = "vrm"
    j = rig(False)
    j["extensionsUsed"] = ["VRM"]
    j["extensions"] = {"VRM": {"humanoid": {"humanBones": [{"bone": "hips", "node": 0.5}]}}}
    text = dumps(j).replace(b'"node":0.5', b'"node":1e300')
    add("vrm_bone_node_1e300.vrm", glb(None, RIG_BIN, raw_json=text), c, "refused",
        ["VRM humanoid bone 'hips' names nodes[-1]"], "load",
        "a VRM bone at node 1e300: converting it to int was undefined")
    j = rig(False)
    j["extensionsUsed"] = ["VRMC_vrm"]
    j["extensions"] = {"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": {"b" * (1 << 20): {"node": 99}}}}}
    add("vrm_bone_name_1mb.vrm", glb(j, RIG_BIN), c, "refused", ["VRM humanoid bone 'bbbb", "names nodes[99]"], "load",
        "a 1 MB bone name in a refusal: 64 bytes of it are quoted")
    j = rig(False)
    j["extensionsUsed"] = ["VRMC_vrm"]
    j["extensions"] = {"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": {
        "bone%d" % i: {"node": 1} for i in range(50000)}}}}
    add("vrm_50000_bones.vrm", glb(j, RIG_BIN), c, "loads", [], "load", "50,000 unknown VRM bones")


def bad_values():
    c = "bad_values"
    j = rig()
    j["nodes"][1]["matrix"] = [0] * 500000
    del j["nodes"][1]["translation"]
    add("matrix_500k_values.gltf", dumps(j), c, "refused", ["nodes[1].matrix has 500000 values, not 16"], "load",
        "a matrix of half a million numbers")
    j = rig()
    text = with_number(j, ["accessors", 1, "max", 1], "1e300")
    add("bounds_1e300.gltf", text, c, "refused", ["meshes[0].primitives[0].POSITION bounds are not finite"], "load",
        "a POSITION max of 1e300: past float")

    def joints_rig(value):
        b = bytearray(RIG_BIN)
        j = rig()
        # JOINTS_0 as floats: a view of 64 bytes after the weights.
        b += struct.pack("<4f", value, 0, 0, 0) * 4
        j["bufferViews"].append({"buffer": 0, "byteOffset": 320, "byteLength": 64})
        j["accessors"][2] = {"bufferView": 4, "componentType": FLOAT, "count": 4, "type": "VEC4"}
        j["buffers"] = [{"byteLength": len(b), "uri": data_uri(bytes(b))}]
        return dumps(j)

    j = rig()
    j["meshes"][0]["primitives"][0]["targets"] = [{"A%d" % i: 99 for i in range(150000)}]
    add("morph_target_150k_broken.gltf", dumps(j), c, "loads",
        ["targets[0].A0 names accessors[99], which does not exist", "(and 149999 more morph target accessors)"], "load",
        "one morph target of 150,000 attributes naming an accessor that does not exist: a warning, each checked once")

    add("joints_float_nan.gltf", joints_rig(float("nan")), c, "refused", ["JOINTS_0 names joint nan of skins[0]"],
        "load", "a JOINTS value NaN: converting it to size_t was undefined")
    add("joints_float_1e30.gltf", joints_rig(1e30), c, "refused", ["JOINTS_0 names joint 1e+30 of skins[0]"], "load",
        "a JOINTS value 1e30")
    add("joints_float_negative.gltf", joints_rig(-1.0), c, "refused", ["JOINTS_0 names joint -1 of skins[0]"], "load",
        "a JOINTS value -1")
    add("joints_float_fraction.gltf", joints_rig(1.5), c, "loads", [], "load",
        "a JOINTS value 1.5: joint 1, as before")


def main():
    global out_dir
    if len(sys.argv) != 2:
        sys.exit("usage: make_hostile.py OUTDIR")
    out_dir = sys.argv[1]
    os.makedirs(out_dir, exist_ok=True)
    for old in os.listdir(out_dir):  # a file renamed since the last run must not linger
        if old.endswith((".gltf", ".glb", ".vrm")) or old == "manifest.json":
            os.remove(os.path.join(out_dir, old))
    for make in (deep_json, huge_numbers, byte_stride, sparse, glb_chunks, images, paths, many, shared_mesh,
                 node_tree, strings, vrm, bad_values):
        make()
    names = [e["file"] for e in entries]
    assert len(names) == len(set(names)), "two entries with one name"
    manifest = {"options": SERVER, "defaults": DEFAULTS, "files": entries}
    with open(os.path.join(out_dir, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1, sort_keys=True)
        f.write("\n")


if __name__ == "__main__":
    main()
