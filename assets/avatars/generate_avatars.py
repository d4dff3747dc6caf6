#!/usr/bin/env python3
"""Writes Embody's default avatars: skinned humanoid .glb files and their corpus-style labels.

Python 3 standard library only. The output is deterministic (same bytes on every run).

    python3 assets/avatars/generate_avatars.py [--out DIR] [--labels DIR]

--out defaults to this script's folder (assets/avatars/), --labels to tests/data/avatar_labels/.
Besides the .glb files it writes avatars.json into --out: the display name and licence of each
avatar, which the server's avatar catalog reads, for these and for the CC0 characters bundled
beside them (BUNDLED below; LICENSE.md says where each came from). The one marked "default" is
what a user who picks nothing wears.

Every avatar is the same kind of body (a mannequin of capsules: pelvis, waist, chest, neck,
head with eyes and nose, clavicles, upper arms, forearms, palms, five fingers, thighs, shins,
feet, toes), each part skinned to its bone with a blend into the neighbouring bone near the
joints. What differs is the rig convention:

  embody_mixamo_t.glb    Mixamo names (mixamorig:Hips ...), T-pose, metres, every rest rotation
                         identity, nodes listed children first (hips last), 1.75 m.
  embody_blender_a.glb   Blender/Rigify names (pelvis, spine.001, upper_arm.L, f_index.01.L ...),
                         A-pose, authored in centimetres under an `Armature` node scaled 0.01,
                         each bone's local +Y along the bone (Blender bone roll), 1.65 m.
  embody_compact_zup.glb KayKit-like lowercase .l/.r names, no clavicles, no neck, two-segment
                         fingers, arms 30 degrees down, authored Z-up facing -Y under a `Root`
                         node rotated -90 degrees about X, 1.58 m.

All of them end up Y-up, facing +Z, the avatar's own left at +X (glTF convention).
"""

import json
import math
import os
import struct
import sys

# ---------------------------------------------------------------------------------------------
# small vector / rotation / similarity-transform helpers (3x3 matrices are tuples of rows)


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def normalize(a):
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def lerp(a, b, t):
    return a + (b - a) * t


IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def mat_mul(a, b):
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def mat_vec(m, v):
    return (dot(m[0], v), dot(m[1], v), dot(m[2], v))


def transpose(m):
    return tuple(tuple(m[j][i] for j in range(3)) for i in range(3))


def from_columns(x, y, z):
    return ((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]))


def rot_axis(axis, degrees):
    x, y, z = normalize(axis)
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    t = 1.0 - c
    return ((t * x * x + c, t * x * y - s * z, t * x * z + s * y),
            (t * x * y + s * z, t * y * y + c, t * y * z - s * x),
            (t * x * z - s * y, t * y * z + s * x, t * z * z + c))


def quat_from_mat(m):
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s)
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2.0
        q = (0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s)
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2.0
        q = ((m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s)
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2.0
        q = ((m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s)
    if q[3] < 0.0:
        q = tuple(-c for c in q)
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


def mat_from_quat(q):
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


# A similarity transform (R, s, t): p -> s * R p + t. Node TRS here never has non-uniform scale.

def sim_compose(a, b):
    ra, sa, ta = a
    rb, sb, tb = b
    return (mat_mul(ra, rb), sa * sb, add(mul(mat_vec(ra, tb), sa), ta))


def sim_inverse(a):
    r, s, t = a
    rt = transpose(r)
    return (rt, 1.0 / s, mul(mat_vec(rt, t), -1.0 / s))


def sim_point(a, p):
    r, s, t = a
    return add(mul(mat_vec(r, p), s), t)


def sim_matrix(a):
    """Column-major 4x4 of a similarity transform, as glTF stores matrices."""
    r, s, t = a
    return [r[0][0] * s, r[1][0] * s, r[2][0] * s, 0.0,
            r[0][1] * s, r[1][1] * s, r[2][1] * s, 0.0,
            r[0][2] * s, r[1][2] * s, r[2][2] * s, 0.0,
            t[0], t[1], t[2], 1.0]


def clean(x, digits):
    """Rounds for the JSON (stable text across platforms) and turns -0.0 into 0.0."""
    return round(x, digits) + 0.0


def f32(x):
    return struct.unpack('<f', struct.pack('<f', x))[0]


# ---------------------------------------------------------------------------------------------
# The body: joint positions (metres, rest pose, Y up, facing +Z, left at +X) and mesh parts.

SIDES = (('L', 1.0), ('R', -1.0))
FINGERS = ('thumb', 'index', 'middle', 'ring', 'little')


def build_body(cfg):
    """Returns (joints, parts). joints: list of (key, parent_key, position) in pre-order;
    parts: mesh parts, dicts with bone, a, b, w, radii, material and blend neighbours."""
    H = cfg['height']
    k = H / 1.75                       # everything is designed for 1.75 m and scaled
    sw, hw, cw = cfg['shoulder_width'], cfg['hip_width'], cfg['chest_width']
    head_scale = cfg.get('head_scale', 1.0)

    def P(x, y, z):
        return (x * k, y * k, z * k)

    pos = {}
    parent = {}
    order = []

    def joint(key, par, p):
        pos[key] = p
        parent[key] = par
        order.append(key)

    # spine chain (a slight S-curve, as a real spine has)
    joint('hips', None, P(0.0, 0.96, 0.0))
    joint('spine', 'hips', P(0.0, 1.04, -0.006))
    chest_parent = 'spine'
    if cfg['spine1']:
        joint('spine1', 'spine', P(0.0, 1.15, -0.012))
        chest_parent = 'spine1'
        joint('chest', chest_parent, P(0.0, 1.26, -0.016))
    else:
        joint('chest', chest_parent, P(0.0, 1.21, -0.014))
    head_y = 1.565
    if cfg['neck']:
        joint('neck', 'chest', P(0.0, 1.46, -0.012))
        joint('head', 'neck', P(0.0, head_y, -0.004))
    else:
        joint('head', 'chest', P(0.0, head_y - 0.02, -0.006))
    joint('head_end', 'head', (0.0, H, -0.004 * k))

    # arms, built in a T-pose, then rotated down about the upper arm joint
    finger_defs = {
        # root offset from the wrist, direction, segment lengths (3 segments)
        'thumb': ((0.022, -0.012, 0.022), (0.60, -0.15, 0.78), (0.036, 0.030, 0.026)),
        'index': ((0.086, 0.0, 0.027), (1.0, -0.03, 0.07), (0.040, 0.025, 0.020)),
        'middle': ((0.089, 0.0, 0.008), (1.0, -0.03, 0.0), (0.045, 0.028, 0.022)),
        'ring': ((0.085, 0.0, -0.011), (1.0, -0.03, -0.06), (0.042, 0.026, 0.020)),
        'little': ((0.077, 0.0, -0.028), (1.0, -0.03, -0.13), (0.032, 0.021, 0.018)),
    }
    for side, sx in SIDES:
        arm_keys = []
        if cfg['clavicle']:
            joint(side + '_shoulder', 'chest', P(0.045 * sx, 1.415, -0.004))
            arm_parent = side + '_shoulder'
        else:
            arm_parent = 'chest'
        sh = P(0.175 * sx * sw, 1.41, -0.012)
        joint(side + '_upperarm', arm_parent, sh)
        joint(side + '_forearm', side + '_upperarm', add(sh, P(0.28 * sx, 0.0, -0.004)))
        wrist = add(sh, P(0.53 * sx, 0.0, 0.0))
        joint(side + '_hand', side + '_forearm', wrist)
        arm_keys += [side + '_upperarm', side + '_forearm', side + '_hand']
        for f in FINGERS:
            root, d, lengths = finger_defs[f]
            d = normalize((d[0] * sx, d[1], d[2]))
            if cfg['finger_segments'] == 2:
                lengths = (lengths[0] + lengths[1], lengths[2])
            p = add(wrist, P(root[0] * sx, root[1], root[2]))
            par = side + '_hand'
            curl = 5.0 if f == 'thumb' else 7.0     # a relaxed hand: each segment bends a little
            for i, seg in enumerate(lengths):
                key = '%s_%s%d' % (side, f, i + 1)
                joint(key, par, p)
                arm_keys.append(key)
                par = key
                p = add(p, mul(d, seg * k))
                d = normalize(mat_vec(rot_axis(cross(d, (0.0, -1.0, 0.0)), curl), d))
            joint('%s_%s_end' % (side, f), par, p)
            arm_keys.append('%s_%s_end' % (side, f))
        if cfg['arm_down'] != 0.0:
            rot = rot_axis((0.0, 0.0, 1.0), -cfg['arm_down'] * sx)
            for key in arm_keys:
                pos[key] = add(sh, mat_vec(rot, sub(pos[key], sh)))

    # legs
    for side, sx in SIDES:
        x = 0.09 * sx * hw
        joint(side + '_thigh', 'hips', P(x, 0.91, 0.0))
        joint(side + '_shin', side + '_thigh', P(x, 0.50, 0.012))
        joint(side + '_foot', side + '_shin', P(x, 0.085, -0.015))
        joint(side + '_toes', side + '_foot', P(x * 1.04, 0.026, 0.115))
        joint(side + '_toes_end', side + '_toes', P(x * 1.04, 0.026, 0.19))

    # ------------------------------------------------------------------ mesh parts
    parts = []

    def part(bone, a, b, w, ra, rb, ra1=None, rb1=None, cap=None, mat='body', prev=None, nxt=None,
             around=12, rings=3, cap_rings=3, axis=None):
        parts.append(dict(bone=bone, a=a, b=b, w=w, ra=ra * k, rb=rb * k,
                          ra1=(ra if ra1 is None else ra1) * k, rb1=(rb if rb1 is None else rb1) * k,
                          cap=(min(ra, rb) if cap is None else cap) * k, mat=mat, prev=prev, next=nxt,
                          around=around, rings=rings, cap_rings=cap_rings, axis=axis))

    X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    spine_next = 'spine1' if cfg['spine1'] else 'chest'
    part('hips', add(pos['hips'], P(0, -0.05, 0)), pos['spine'], X, 0.150 * hw, 0.105, cap=0.06,
         nxt='spine', around=16)
    part('spine', pos['spine'], pos[spine_next], X, 0.138 * (hw + cw) / 2, 0.097, cap=0.05,
         prev='hips', nxt=spine_next, around=16)
    if cfg['spine1']:
        part('spine1', pos['spine1'], pos['chest'], X, 0.148 * cw, 0.102, cap=0.05, prev='spine',
             nxt='chest', around=16)
    chest_top = add(pos['neck'] if cfg['neck'] else pos['head'], P(0, -0.035, -0.004))
    part('chest', pos['chest'], chest_top, X, 0.155 * cw, 0.105, 0.172 * sw, 0.100, cap=0.055,
         prev='spine1' if cfg['spine1'] else 'spine', around=16, rings=4)
    if cfg['neck']:
        part('neck', pos['neck'], pos['head'], Z, 0.046, 0.046, cap=0.04, mat='skin', prev='chest',
             nxt='head', rings=2, cap_rings=2)
    else:
        part('head', add(pos['chest'], P(0, 0.16, 0)), pos['head'], Z, 0.05, 0.05, cap=0.04,
             mat='skin', prev='chest', rings=2, cap_rings=2)
    hr = (0.085 * head_scale, 0.105 * head_scale, 0.100 * head_scale)
    hc = (0.0, H - hr[1] * k, 0.012 * k)
    part('head', hc, hc, X, hr[0], hr[2], cap=hr[1], mat='skin', axis=Y, around=16, rings=0,
         cap_rings=6)
    for sx in (1.0, -1.0):   # eyes
        e = add(hc, P(0.034 * sx * head_scale, 0.012 * head_scale, 0.083 * head_scale))
        part('head', e, e, X, 0.016, 0.016, cap=0.016, mat='dark', axis=Z, around=8, rings=0,
             cap_rings=3)
    nose = add(hc, P(0.0, -0.018 * head_scale, 0.098 * head_scale))
    part('head', nose, nose, X, 0.014, 0.018, cap=0.022, mat='skin', axis=Y, around=8, rings=0,
         cap_rings=3)

    for side, sx in SIDES:
        up_prev = 'chest'
        if cfg['clavicle']:
            part(side + '_shoulder', pos[side + '_shoulder'], pos[side + '_upperarm'], Z, 0.05, 0.05,
                 prev='chest', nxt=side + '_upperarm', rings=2)
            up_prev = side + '_shoulder'
        part(side + '_upperarm', pos[side + '_upperarm'], pos[side + '_forearm'], Z, 0.050, 0.048,
             0.040, 0.039, cap=0.045, prev=up_prev, nxt=side + '_forearm')
        part(side + '_forearm', pos[side + '_forearm'], pos[side + '_hand'], Z, 0.039, 0.037, 0.030,
             0.027, cap=0.035, prev=side + '_upperarm', nxt=side + '_hand')
        hand_dir = normalize(sub(pos[side + '_middle1'], pos[side + '_hand']))
        palm_w = Z                                  # the palm's width runs front to back
        part(side + '_hand', add(pos[side + '_hand'], mul(hand_dir, 0.012 * k)),
             sub(pos[side + '_middle1'], mul(hand_dir, 0.008 * k)), palm_w, 0.040, 0.015, cap=0.016,
             mat='skin', prev=side + '_forearm', around=12, rings=2, cap_rings=2)
        for f in FINGERS:
            r0, r1 = (0.0125, 0.0105) if f == 'thumb' else (0.0098, 0.0085)
            if f == 'little':
                r0, r1 = 0.0088, 0.0076
            n = cfg['finger_segments']
            for i in range(1, n + 1):
                key = '%s_%s%d' % (side, f, i)
                tail = '%s_%s%d' % (side, f, i + 1) if i < n else '%s_%s_end' % (side, f)
                ra = lerp(r0, r1, (i - 1) / n)
                rb = lerp(r0, r1, i / n)
                part(key, pos[key], pos[tail], Z, ra, ra * 0.92, rb, rb * 0.92, cap=ra * 0.9, mat='skin',
                     prev=(side + '_hand') if i == 1 else '%s_%s%d' % (side, f, i - 1),
                     nxt=tail if i < n else None, around=6, rings=1, cap_rings=2)

        part(side + '_thigh', pos[side + '_thigh'], pos[side + '_shin'], Z, 0.078, 0.076, 0.056,
             0.054, cap=0.06, prev='hips', nxt=side + '_shin', rings=4)
        part(side + '_shin', pos[side + '_shin'], pos[side + '_foot'], Z, 0.053, 0.052, 0.038, 0.037,
             cap=0.04, prev=side + '_thigh', nxt=side + '_foot', rings=4)
        fx = pos[side + '_foot'][0]
        tx = pos[side + '_toes'][0]
        # X across the foot, Y up: the foot's flat sole lies at y = 0
        part(side + '_foot', (fx, 0.040 * k, -0.050 * k), (tx, 0.040 * k, pos[side + '_toes'][2]), X,
             0.046, 0.040, cap=0.035, mat='dark', nxt=side + '_toes')
        part(side + '_toes', (tx, 0.025 * k, pos[side + '_toes'][2]), (tx, 0.025 * k,
             pos[side + '_toes_end'][2] - 0.02 * k), X, 0.044, 0.025, cap=0.02, mat='dark',
             prev=side + '_foot', rings=1, cap_rings=2)

    joints = [(key, parent[key], pos[key]) for key in order]
    return joints, parts


def capsule(p):
    """Vertices (position, bone weights) and triangles of one part, in world space."""
    a, b = p['a'], p['b']
    d = sub(b, a)
    L = length(d)
    axis = normalize(d) if L > 1e-9 else normalize(p['axis'])
    w = p['w']
    u = sub(w, mul(axis, dot(w, axis)))
    if length(u) < 1e-6:
        u = cross(axis, (0.0, 1.0, 0.0)) if abs(axis[1]) < 0.9 else cross(axis, (1.0, 0.0, 0.0))
    u = normalize(u)
    v = cross(axis, u)
    n_around, n_cyl, n_cap, cap = p['around'], p['rings'], p['cap_rings'], p['cap']

    rings = []    # (axial offset from a, radius along u, radius along v)
    for i in range(1, n_cap + 1):
        phi = -math.pi / 2 + i * (math.pi / 2) / n_cap
        s = math.cos(phi)
        rings.append((cap * math.sin(phi), p['ra'] * s, p['rb'] * s))
    for i in range(1, n_cyl + 1):
        f = i / (n_cyl + 1)
        rings.append((L * f, lerp(p['ra'], p['ra1'], f), lerp(p['rb'], p['rb1'], f)))
    for i in range(0 if L > 1e-9 else 1, n_cap):
        phi = i * (math.pi / 2) / n_cap
        s = math.cos(phi)
        rings.append((L + cap * math.sin(phi), p['ra1'] * s, p['rb1'] * s))

    def weights(axial):
        t = axial / L if L > 1e-9 else 0.5
        bw = 0.22
        wp = 0.5 * min(max(1.0 - t / bw, 0.0), 1.0) if p['prev'] else 0.0
        wn = 0.5 * min(max((t - (1.0 - bw)) / bw, 0.0), 1.0) if p['next'] else 0.0
        out = [(p['bone'], 1.0 - wp - wn)]
        if wp > 0.0:
            out.append((p['prev'], wp))
        if wn > 0.0:
            out.append((p['next'], wn))
        return out

    verts = [(add(a, mul(axis, -cap)), weights(-cap))]
    for axial, ra, rb in rings:
        c = add(a, mul(axis, axial))
        wt = weights(axial)
        for j in range(n_around):
            th = 2.0 * math.pi * j / n_around
            verts.append((add(c, add(mul(u, ra * math.cos(th)), mul(v, rb * math.sin(th)))), wt))
    verts.append((add(a, mul(axis, L + cap)), weights(L + cap)))

    tris = []
    last = len(verts) - 1
    for j in range(n_around):
        j1 = (j + 1) % n_around
        tris.append((0, 1 + j1, 1 + j))
    for r in range(len(rings) - 1):
        o0, o1 = 1 + r * n_around, 1 + (r + 1) * n_around
        for j in range(n_around):
            j1 = (j + 1) % n_around
            tris.append((o0 + j, o0 + j1, o1 + j1))
            tris.append((o0 + j, o1 + j1, o1 + j))
    o = 1 + (len(rings) - 1) * n_around
    for j in range(n_around):
        j1 = (j + 1) % n_around
        tris.append((o + j, o + j1, last))
    return verts, tris


def vertex_normals(positions, tris):
    acc = [(0.0, 0.0, 0.0)] * len(positions)
    for i0, i1, i2 in tris:
        n = cross(sub(positions[i1], positions[i0]), sub(positions[i2], positions[i0]))
        acc[i0] = add(acc[i0], n)
        acc[i1] = add(acc[i1], n)
        acc[i2] = add(acc[i2], n)
    return [normalize(n) for n in acc]


# ---------------------------------------------------------------------------------------------
# Rig conventions: names, rest rotations, wrappers, node order

MIXAMO_FINGER = {'thumb': 'Thumb', 'index': 'Index', 'middle': 'Middle', 'ring': 'Ring', 'little': 'Pinky'}
RIGIFY_FINGER = {'thumb': 'thumb', 'index': 'f_index', 'middle': 'f_middle', 'ring': 'f_ring',
                 'little': 'f_pinky'}
COMPACT_FINGER = {'thumb': 'thumb', 'index': 'index', 'middle': 'middle', 'ring': 'ring', 'little': 'pinky'}


def mixamo_name(key):
    fixed = {'hips': 'Hips', 'spine': 'Spine', 'spine1': 'Spine1', 'chest': 'Spine2', 'neck': 'Neck',
             'head': 'Head', 'head_end': 'HeadTop_End'}
    if key in fixed:
        return 'mixamorig:' + fixed[key]
    side, rest = key.split('_', 1)
    s = 'Left' if side == 'L' else 'Right'
    limb = {'shoulder': 'Shoulder', 'upperarm': 'Arm', 'forearm': 'ForeArm', 'hand': 'Hand',
            'thigh': 'UpLeg', 'shin': 'Leg', 'foot': 'Foot', 'toes': 'ToeBase', 'toes_end': 'Toe_End'}
    if rest in limb:
        return 'mixamorig:' + s + limb[rest]
    f = rest.rstrip('0123456789').replace('_end', '')
    n = '4' if rest.endswith('_end') else rest[len(f):]
    return 'mixamorig:%sHand%s%s' % (s, MIXAMO_FINGER[f], n)


def rigify_name(key):
    fixed = {'hips': 'pelvis', 'spine': 'spine', 'chest': 'spine.001', 'neck': 'neck', 'head': 'head',
             'head_end': 'head_end'}
    if key in fixed:
        return fixed[key]
    side, rest = key.split('_', 1)
    limb = {'shoulder': 'shoulder', 'upperarm': 'upper_arm', 'forearm': 'forearm', 'hand': 'hand',
            'thigh': 'thigh', 'shin': 'shin', 'foot': 'foot', 'toes': 'toe'}
    if rest in limb:
        return '%s.%s' % (limb[rest], side)
    if rest == 'toes_end':
        return 'toe.%s_end' % side
    f = rest.rstrip('0123456789').replace('_end', '')
    if rest.endswith('_end'):
        return '%s.03.%s_end' % (RIGIFY_FINGER[f], side)
    return '%s.%02d.%s' % (RIGIFY_FINGER[f], int(rest[len(f):]), side)


def compact_name(key):
    fixed = {'hips': 'hips', 'spine': 'spine', 'chest': 'chest', 'head': 'head', 'head_end': 'head_end'}
    if key in fixed:
        return fixed[key]
    side, rest = key.split('_', 1)
    s = side.lower()
    limb = {'upperarm': 'upperarm', 'forearm': 'lowerarm', 'hand': 'hand', 'thigh': 'upperleg',
            'shin': 'lowerleg', 'foot': 'foot', 'toes': 'toes', 'toes_end': 'toes_end'}
    if rest in limb:
        return '%s.%s' % (limb[rest], s)
    f = rest.rstrip('0123456789').replace('_end', '')
    if rest.endswith('_end'):
        return '%s_end.%s' % (COMPACT_FINGER[f], s)
    return '%s_%02d.%s' % (COMPACT_FINGER[f], int(rest[len(f):]), s)


SLOTS = [('hips', 'hips'), ('spine', 'spine'), ('chest', 'chest'), ('neck', 'neck'), ('head', 'head')]
for _side, _word in (('L', 'left'), ('R', 'right')):
    SLOTS += [(_word + 'Shoulder', _side + '_shoulder'), (_word + 'UpperArm', _side + '_upperarm'),
              (_word + 'LowerArm', _side + '_forearm'), (_word + 'Hand', _side + '_hand')]
for _side, _word in (('L', 'left'), ('R', 'right')):
    SLOTS += [(_word + 'UpperLeg', _side + '_thigh'), (_word + 'LowerLeg', _side + '_shin'),
              (_word + 'Foot', _side + '_foot'), (_word + 'Toes', _side + '_toes')]
for _side, _word in (('L', 'left'), ('R', 'right')):
    for _f in FINGERS:
        SLOTS.append((_word + _f.capitalize(), '%s_%s1' % (_side, _f)))


AVATARS = [
    dict(stem='embody_mixamo_t', title='Embody Blue (Mixamo rig, T-pose)', height=1.75, arm_down=0.0, spine1=True, neck=True, clavicle=True,
         finger_segments=3, shoulder_width=1.0, hip_width=1.0, chest_width=1.0, naming=mixamo_name,
         rotations='identity', wrapper=None, node_order='children_first',
         colors=dict(body=(0.16, 0.38, 0.72), skin=(0.93, 0.76, 0.62), dark=(0.10, 0.10, 0.12)),
         notes='Embody default avatar (generated): Mixamo names, T-pose, metres, identity rest '
               'rotations, nodes listed children first; chest = Spine2 (neck and clavicles hang from it).'),
    dict(stem='embody_blender_a', title='Embody Red (Blender rig, A-pose, centimetres)', height=1.65, arm_down=45.0, spine1=False, neck=True, clavicle=True,
         finger_segments=3, shoulder_width=0.93, hip_width=1.08, chest_width=0.95, naming=rigify_name,
         rotations='bone_y', wrapper=('Armature', IDENTITY, 0.01), node_order='parents_first',
         colors=dict(body=(0.78, 0.30, 0.20), skin=(0.80, 0.60, 0.47), dark=(0.13, 0.10, 0.10)),
         notes='Embody default avatar (generated): Blender/Rigify .L/.R names, A-pose (arms 45 deg '
               'down), centimetres under Armature (scale 0.01), bone Y axes along the bones.'),
    dict(stem='embody_compact_zup', title='Embody Green (compact rig, Z-up source)', height=1.58, arm_down=30.0, spine1=False, neck=False, clavicle=False,
         finger_segments=2, shoulder_width=1.02, hip_width=1.05, chest_width=1.05, head_scale=1.12,
         naming=compact_name, rotations='identity',
         wrapper=('Root', rot_axis((1.0, 0.0, 0.0), -90.0), 1.0), node_order='parents_first',
         colors=dict(body=(0.28, 0.60, 0.33), skin=(0.66, 0.48, 0.36), dark=(0.12, 0.12, 0.10)),
         notes='Embody default avatar (generated): KayKit-like .l/.r names, no neck, no clavicles '
               '(head and upper arms hang from chest), two-bone fingers, arms 30 deg down, authored '
               'Z-up facing -Y under Root rotated -90 deg about X.'),
]


def world_rotations(cfg, joints):
    """Rest world rotation of every joint (in the avatar's Y-up world)."""
    if cfg['rotations'] == 'identity':
        base = cfg['wrapper'][1] if cfg['wrapper'] else IDENTITY
        return {key: base for key, _, _ in joints}
    # Blender: each bone's +Y runs from its head to its tail (the main child), Z toward the front
    # (toward up for bones that point forward), X = Y x Z.
    pos = {key: p for key, _, p in joints}
    children = {}
    for key, par, _ in joints:
        children.setdefault(par, []).append(key)
    main_child = {'hips': 'spine', 'chest': 'neck' if 'neck' in pos else 'head'}
    rots = {}
    for key, par, p in joints:
        kids = children.get(key, [])
        if not kids:                         # end bone: the parent's frame
            rots[key] = rots[par]
            continue
        tail = main_child.get(key)
        if tail is None:
            tail = next((c for c in kids if c.endswith('middle1')), kids[0])
        y = normalize(sub(pos[tail], p))
        ref = (0.0, 1.0, 0.0) if abs(y[2]) > 0.8 else (0.0, 0.0, 1.0)
        z = normalize(sub(ref, mul(y, dot(ref, y))))
        x = cross(y, z)
        rots[key] = from_columns(x, y, z)
    return rots


# ---------------------------------------------------------------------------------------------
# glTF writing


class Bin:
    def __init__(self):
        self.data = bytearray()
        self.views = []
        self.accessors = []

    def add(self, raw, target=None):
        while len(self.data) % 4:
            self.data.append(0)
        view = {'buffer': 0, 'byteOffset': len(self.data), 'byteLength': len(raw)}
        if target:
            view['target'] = target
        self.data += raw
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, fmt, ctype, count, typ, values, target=None, minmax=False, normalized=False):
        raw = struct.pack('<' + fmt * len(values), *values)
        acc = {'bufferView': self.add(raw, target), 'componentType': ctype, 'count': count, 'type': typ}
        if normalized:
            acc['normalized'] = True
        if minmax:
            n = len(values) // count
            acc['min'] = [min(f32(values[i]) for i in range(c, len(values), n)) for c in range(n)]
            acc['max'] = [max(f32(values[i]) for i in range(c, len(values), n)) for c in range(n)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def make_avatar(cfg):
    joints, parts = build_body(cfg)
    keys = [k for k, _, _ in joints]
    parent = {k: par for k, par, _ in joints}
    wpos = {k: p for k, _, p in joints}
    wrot = world_rotations(cfg, joints)

    # ideal world transforms of the wrapper and of every joint
    if cfg['wrapper']:
        wname, wr, ws = cfg['wrapper']
        wrapper_world = (wr, ws, (0.0, 0.0, 0.0))
    else:
        wrapper_world = (IDENTITY, 1.0, (0.0, 0.0, 0.0))
    scale = wrapper_world[1]
    world = {k: (wrot[k], scale, wpos[k]) for k in keys}

    # local TRS as the file states it (rounded), then the world transforms those really give
    def local_trs(child_world, parent_world):
        r, s, t = sim_compose(sim_inverse(parent_world), child_world)
        q = quat_from_mat(r)
        return ([clean(c, 6) for c in t], [clean(c, 7) for c in q], s)

    node_trs = {}
    file_world = {}
    if cfg['wrapper']:
        q = [clean(c, 7) for c in quat_from_mat(wrapper_world[0])]
        node_trs['__wrapper'] = ([0.0, 0.0, 0.0], q, scale)
        file_world['__wrapper'] = (mat_from_quat(q), scale, (0.0, 0.0, 0.0))
    for k in keys:
        par = parent[k]
        pw = world[par] if par else wrapper_world
        t, q, s = local_trs(world[k], pw)
        node_trs[k] = (t, q, 1.0)
        pf = file_world[par] if par else (file_world['__wrapper'] if cfg['wrapper'] else None)
        local = (mat_from_quat(q), 1.0, tuple(t))
        file_world[k] = sim_compose(pf, local) if pf else local
    mesh_frame = file_world['__wrapper'] if cfg['wrapper'] else (IDENTITY, 1.0, (0.0, 0.0, 0.0))
    to_mesh = sim_inverse(mesh_frame)

    # node order
    names = {k: cfg['naming'](k) for k in keys}
    order = list(keys)
    if cfg['node_order'] == 'children_first':
        order = order[::-1]
    node_list = []
    if cfg['wrapper']:
        node_list.append('__wrapper')
    node_list += order
    node_list.append('__mesh')
    index = {k: i for i, k in enumerate(node_list)}

    nodes = []
    for k in node_list:
        if k == '__mesh':
            nodes.append({'name': 'body', 'mesh': 0, 'skin': 0})
            continue
        t, q, s = node_trs[k]
        node = {'name': cfg['wrapper'][0] if k == '__wrapper' else names[k]}
        kids = [index[c] for c in keys if parent[c] == k] if k != '__wrapper' else [index[keys[0]]]
        if kids:
            node['children'] = kids
        if any(c != 0.0 for c in t):
            node['translation'] = t
        if q != [0.0, 0.0, 0.0, 1.0]:
            node['rotation'] = q
        if s != 1.0:
            node['scale'] = [s, s, s]
        nodes.append(node)

    # mesh: one primitive per material, vertices in the mesh frame
    joint_slot = {k: i for i, k in enumerate(keys)}
    bin_ = Bin()
    materials = []
    primitives = []
    for mi, mat in enumerate(('body', 'skin', 'dark')):
        c = cfg['colors'][mat]
        materials.append({'name': mat, 'pbrMetallicRoughness': {
            'baseColorFactor': [c[0], c[1], c[2], 1.0], 'metallicFactor': 0.0,
            'roughnessFactor': 0.9 if mat == 'dark' else 0.7}})
        positions, weights, tris = [], [], []
        for p in parts:
            if p['mat'] != mat:
                continue
            verts, ptris = capsule(p)
            base = len(positions)
            for vp, vw in verts:
                positions.append(vp)
                weights.append(vw)
            tris += [(a + base, b + base, c2 + base) for a, b, c2 in ptris]
        normals = vertex_normals(positions, tris)
        pos_flat, nrm_flat, jnt_flat, wgt_flat = [], [], [], []
        for vp, vn, vw in zip(positions, normals, weights):
            pos_flat += sim_point(to_mesh, vp)
            nrm_flat += normalize(mat_vec(transpose(mesh_frame[0]), vn))
            vw = sorted(vw, key=lambda e: -e[1])
            js = [joint_slot[b] for b, _ in vw] + [0] * (4 - len(vw))
            ws = [w for _, w in vw] + [0.0] * (4 - len(vw))
            jnt_flat += js
            wgt_flat += ws
        idx_flat = [i for t in tris for i in t]
        n = len(positions)
        attrs = {
            'POSITION': bin_.accessor('f', 5126, n, 'VEC3', pos_flat, 34962, minmax=True),
            'NORMAL': bin_.accessor('f', 5126, n, 'VEC3', nrm_flat, 34962),
            'JOINTS_0': bin_.accessor('B', 5121, n, 'VEC4', jnt_flat, 34962),
            'WEIGHTS_0': bin_.accessor('f', 5126, n, 'VEC4', wgt_flat, 34962),
        }
        ind = bin_.accessor('H', 5123, len(idx_flat), 'SCALAR', idx_flat, 34963)
        primitives.append({'attributes': attrs, 'indices': ind, 'material': mi, 'mode': 4})

    ibm = []
    for k in keys:
        ibm += sim_matrix(sim_compose(sim_inverse(file_world[k]), mesh_frame))
    ibm_acc = bin_.accessor('f', 5126, len(keys), 'MAT4', ibm)

    roots = [index['__wrapper']] if cfg['wrapper'] else [index[keys[0]]]
    roots.append(index['__mesh'])
    gltf = {
        'asset': {'version': '2.0', 'generator': 'Embody assets/avatars/generate_avatars.py',
                  'copyright': 'CC0 1.0: generated by the Embody project'},
        'scene': 0,
        'scenes': [{'name': cfg['stem'], 'nodes': roots}],
        'nodes': nodes,
        'meshes': [{'name': 'body', 'primitives': primitives}],
        'skins': [{'name': 'skeleton', 'joints': [index[k] for k in keys],
                   'inverseBindMatrices': ibm_acc, 'skeleton': index[keys[0]]}],
        'materials': materials,
        'accessors': bin_.accessors,
        'bufferViews': bin_.views,
        'buffers': [{'byteLength': 0}],
    }
    while len(bin_.data) % 4:
        bin_.data.append(0)
    gltf['buffers'][0]['byteLength'] = len(bin_.data)
    js = json.dumps(gltf, separators=(',', ':')).encode('utf-8')
    js += b' ' * ((4 - len(js) % 4) % 4)
    total = 12 + 8 + len(js) + 8 + len(bin_.data)
    glb = (struct.pack('<III', 0x46546C67, 2, total) + struct.pack('<II', len(js), 0x4E4F534A) + js +
           struct.pack('<II', len(bin_.data), 0x004E4942) + bytes(bin_.data))

    bones, node_index = {}, {}
    for slot, key in SLOTS:
        if key in names:
            bones[slot] = names[key]
            node_index[slot] = index[key]
    label = {'file': cfg['stem'] + '.glb', 'humanoid': True, 'bones': bones, 'node_index': node_index,
             'uncertain': [], 'names_mirrored': False, 'up': '+Y', 'forward': '+Z', 'notes': cfg['notes']}
    return glb, (json.dumps(label, indent=2) + '\n').encode('utf-8')


LICENSE = 'CC0-1.0'


# CC0 characters copied unchanged into this folder (not generated): stem -> catalog metadata.
BUNDLED = [
    dict(stem='quaternius_adventurer', name='Adventurer (Quaternius, CC0)', default=True),
    dict(stem='kaykit_knight', name='Knight (KayKit by Kay Lousberg, CC0)'),
]


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    out = here
    labels = os.path.join(here, '..', '..', 'tests', 'data', 'avatar_labels')
    args = list(argv)
    while args:
        a = args.pop(0)
        if a == '--out' and args:
            out = args.pop(0)
        elif a == '--labels' and args:
            labels = args.pop(0)
        else:
            sys.stderr.write(__doc__)
            return 2
    os.makedirs(out, exist_ok=True)
    os.makedirs(labels, exist_ok=True)
    catalog = {}
    for cfg in AVATARS:
        glb, label = make_avatar(cfg)
        with open(os.path.join(out, cfg['stem'] + '.glb'), 'wb') as f:
            f.write(glb)
        with open(os.path.join(labels, cfg['stem'] + '.json'), 'wb') as f:
            f.write(label)
        # a test rig: clients offer people the bundled characters first
        catalog[cfg['stem']] = {'name': cfg['title'], 'license': LICENSE, 'mannequin': True}
        print('%s.glb: %d bytes' % (cfg['stem'], len(glb)))
    for b in BUNDLED:
        catalog[b['stem']] = {'name': b['name'], 'license': LICENSE}
        if b.get('default'):
            catalog[b['stem']]['default'] = True
    # display names and licence for the server's avatar catalog (keys are avatar ids)
    with open(os.path.join(out, 'avatars.json'), 'wb') as f:
        f.write((json.dumps(catalog, indent=2) + '\n').encode('utf-8'))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
