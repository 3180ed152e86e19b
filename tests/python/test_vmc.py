"""`motus live --audio F --realtime --vmc 127.0.0.1:PORT` against python-osc on loopback: every
datagram is an OSC bundle of at most 1200 bytes, only int32/float32/string arguments, every
bone by its Unity name with its rest offset, unit quaternions, exactly one /VMC/Ext/T per frame
with increasing times, and every frame the command reports sending arrives. With --avatar (a
VRM 1.0 file the test writes: A-pose rest, other proportions, no toes) the stream carries that
avatar's bones and offsets instead. Runs on the shipped model when present, else on the tiny
random-weight model in tests/data; the binary and that model must exist (a failure, not a skip).
"""
import json
import math
import os
import pathlib
import re
import socket
import struct
import subprocess

import numpy as np
import soundfile as sf
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
AUDIO = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"
SHIPPED = ROOT / "assets" / "models" / "default.safetensors"
TINY = ROOT / "tests" / "data" / "stream_tiny_random.safetensors"
CANON = json.loads((ROOT / "assets/skeleton/canonical.json").read_text())["bones"]
SECONDS = 3.0


def model():
    return SHIPPED if SHIPPED.exists() else TINY


def short_speech(tmp_path):
    a, rate = sf.read(str(AUDIO), dtype="float32")
    out = tmp_path / "speech3s.wav"
    sf.write(str(out), a[: int(rate * SECONDS)], rate, subtype="PCM_16")
    return out


def messages(packet):
    if not OscBundle.dgram_is_bundle(packet):   # --vmc-unbundled: one bare message per datagram
        yield OscMessage(packet)
        return
    stack = [OscBundle(packet)]
    while stack:
        for item in stack.pop():
            if isinstance(item, OscBundle):
                stack.append(item)
            else:
                yield item


def osc_types(packet):
    """The type tags of every message in a bundle, read from the raw bytes (python-osc turns
    float32 and float64 alike into Python floats)."""
    if not OscBundle.dgram_is_bundle(packet):
        end = packet.index(b"\0")
        addr_len = (end + 4) & ~3
        return [packet[addr_len: packet.index(b"\0", addr_len)].decode()]
    out, off = [], 16
    while off < len(packet):
        (size,) = struct.unpack(">i", packet[off:off + 4])
        msg = packet[off + 4: off + 4 + size]
        end = msg.index(b"\0")
        addr_len = (end + 4) & ~3
        tags = msg[addr_len: msg.index(b"\0", addr_len)].decode()
        out.append(tags)
        off += 4 + size
    return out


FACE = ("A", "I", "U", "E", "O", "Blink", "Joy", "Angry", "Sorrow", "Fun", "LookUp", "LookDown", "LookLeft", "LookRight")
# The plain stream's eyes: under the Head at the default avatar's eye sockets (Unity space).
EYES = {"LeftEye": np.array([-0.032, 0.082, 0.094]), "RightEye": np.array([0.032, 0.082, 0.094])}
FACES = []  # the faces of the frames run_live received, in order (the last run's at the end)


def run_live(tmp_path, extra=(), bundled=True):
    """Runs motus live on 3 s of speech into a loopback receiver; returns (frames, sizes, tags,
    log) where each frame is (time, {bone: (position, rotation)}, root)."""
    assert MOTUS.exists(), f"{MOTUS} is not built"
    assert model().exists(), f"no model: neither {SHIPPED} nor {TINY}"
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.2)
    port = rx.getsockname()[1]
    cmd = [str(MOTUS), "live", "--audio", str(short_speech(tmp_path)), "--realtime", "--vmc", f"127.0.0.1:{port}",
           "--model", str(model()), "--threads", "2", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    frames, sizes, tags, bones, root = [], [], set(), {}, None
    blends, applied = {}, False
    try:
        while True:
            try:
                packet, _ = rx.recvfrom(65536)
            except socket.timeout:
                if proc.poll() is not None:
                    break
                continue
            sizes.append(len(packet))
            assert OscBundle.dgram_is_bundle(packet) == bundled, packet[:16]
            tags.update(osc_types(packet))
            for m in messages(packet):
                assert isinstance(m, OscMessage)
                if m.address in ("/VMC/Ext/Bone/Pos", "/VMC/Ext/Root/Pos"):
                    name, *vals = m.params
                    assert isinstance(name, str) and len(vals) == 7, (m.address, m.params)
                    assert all(isinstance(v, float) and math.isfinite(v) for v in vals)
                    if m.address == "/VMC/Ext/Bone/Pos":
                        assert name not in bones, f"{name} twice in one frame"
                        bones[name] = (np.array(vals[:3]), np.array(vals[3:]))
                    else:
                        assert name == "root"
                        root = np.array(vals)
                elif m.address == "/VMC/Ext/Blend/Val":
                    name, value = m.params
                    assert not applied and isinstance(name, str) and 0.0 <= value <= 1.0, m.params
                    blends[name] = value
                elif m.address == "/VMC/Ext/Blend/Apply":
                    assert m.params == [] and not applied
                    applied = True
                elif m.address == "/VMC/Ext/OK":
                    assert m.params == [1]
                elif m.address == "/VMC/Ext/T":
                    assert len(m.params) == 1 and isinstance(m.params[0], float)
                    # Every frame carries the face: the ten VRM 0.x presets and the four Look*, then one Apply.
                    assert applied and set(blends) == set(FACE), blends
                    frames.append((m.params[0], bones, root))
                    FACES.append(dict(blends))
                    bones, root, blends, applied = {}, None, {}, False
                else:
                    raise AssertionError(f"unexpected address {m.address}")
        log = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
        rx.close()
    assert proc.returncode == 0, log
    assert not bones and root is None, "a frame's bones arrived without its /VMC/Ext/T"
    return frames, sizes, tags, log


def check_stream(frames, sizes, tags, log, bone_offsets, rate=60):
    assert max(sizes) <= 1200
    # Root/Pos and Bone/Pos: a string and seven float32; Blend/Val: a string and a float32;
    # Blend/Apply: nothing; OK: int32; T: float32. No doubles.
    assert tags <= {",sfffffff", ",sf", ",", ",i", ",f"}, tags
    # The speech opens the mouth on some frame (lip sync, docs/vtuber.md "Expressions").
    faces = FACES[-len(frames):]
    assert max(sum(f[v] for v in "AIUEO") for f in faces) > 0.3
    sent = re.search(r"VMC (\d+) frames in (\d+) datagrams \((\d+) send errors", log)
    assert sent, log
    n_sent, n_datagrams, errors = map(int, sent.groups())
    assert errors == 0
    assert len(sizes) == n_datagrams and len(frames) == n_sent, (len(sizes), len(frames), log)
    # 30 poses per second of speech; the sender merges (never splits) frames that come faster
    # than its 60 Hz cap, so at most that many frames and most of them.
    # Below 30 Hz the cap holds over the whole send, which runs a playout delay past the speech.
    upper = math.ceil(30 * SECONDS) if rate >= 30 else math.ceil(rate * (SECONDS + 0.5))
    assert int(0.5 * min(30, rate) * SECONDS) <= len(frames) <= upper
    times = [t for t, _, _ in frames]
    assert all(b > a for a, b in zip(times, times[1:])), "one /VMC/Ext/T per frame, increasing"
    assert all(abs(t * 30 - round(t * 30)) < 1e-3 for t in times), "times are frame times"
    for _, bones, root in frames:
        assert root is not None and root[1] == 0.0  # the floor trajectory
        assert np.allclose(root[3:], [0, 0, 0, 1])
        assert set(bones) == set(bone_offsets)
        for name, (p, q) in bones.items():
            assert abs(np.linalg.norm(q) - 1.0) < 1e-4, name
            if name != "Hips":  # Hips carries its height; the others their rest offsets in Unity space
                assert np.allclose(p, bone_offsets[name], atol=1e-6), (name, p, bone_offsets[name])
        assert bones["Hips"][0][0] == 0.0 and bones["Hips"][0][2] == 0.0 and bones["Hips"][0][1] > 0


def test_unbundled_stream_at_a_lower_rate(tmp_path):
    # Receivers that cannot read bundles get one bare message per datagram, in the same order
    # (T last); --vmc-rate caps the frames per second (the 30 Hz motion merges into 15).
    frames, sizes, tags, log = run_live(tmp_path, ["--vmc-unbundled", "--vmc-rate", "15"], bundled=False)
    check_stream(frames, sizes, tags, log, {**{b["name"]: unity(b["offset"]) for b in CANON}, **EYES}, rate=15)
    assert len(frames) < 0.7 * 30 * SECONDS
    assert len(sizes) == len(frames) * (len(CANON) + len(EYES) + 3 + len(FACE) + 1)   # root, bones, blends, Apply, OK, T: a datagram each


def unity(v):
    return np.array([-v[0], v[1], v[2]])


def test_live_stream_decodes(tmp_path):
    frames, sizes, tags, log = run_live(tmp_path)
    check_stream(frames, sizes, tags, log, {**{b["name"]: unity(b["offset"]) for b in CANON}, **EYES})
    # Motion, not a frozen pose: some bone turns during the stream.
    first, last = frames[0][1], frames[-1][1]
    assert max(1 - abs(float(np.dot(first[n][1], last[n][1]))) for n in first) > 1e-4


def a_pose_avatar():
    """The canonical skeleton without toes, with long upper arms, short forearms and arms resting
    40 degrees down (rotations on the upper-arm nodes), hips at 1.05 m."""
    keep = [b for b in CANON if "Toes" not in b["name"]]
    index = {b["name"]: i for i, b in enumerate(keep)}
    out = []
    for b in keep:
        t = np.array(b["offset"], float)
        if "LowerArm" in b["name"]:
            t *= 1.3
        if b["name"] in ("LeftHand", "RightHand"):
            t *= 0.75
        if b["name"] == "Hips":
            t = np.array([0.0, 1.05, 0.0])
        r = [0.0, 0.0, 0.0, 1.0]
        if b["name"] in ("LeftUpperArm", "RightUpperArm"):
            a = math.radians(-40 if b["name"] == "LeftUpperArm" else 40) / 2
            r = [0.0, 0.0, math.sin(a), math.cos(a)]
        out.append({"name": b["name"], "parent": index[b["parent"]] if b["parent"] else -1, "translation": t,
                    "rotation": r})
    return out


def test_live_stream_retargets_onto_avatar(tmp_path):
    bones = a_pose_avatar()
    vrm = tmp_path / "a_pose.vrm"
    write_vrm(vrm, bones)
    frames, sizes, tags, log = run_live(tmp_path, ["--avatar", str(vrm)])
    assert "retargeting onto" in log, log
    # Every bone the avatar has (and no toes), each at the avatar's own rest offset.
    check_stream(frames, sizes, tags, log, {b["name"]: unity(b["translation"]) for b in bones})


def test_bad_avatar_is_one_line_error(tmp_path):
    bad = tmp_path / "broken.vrm"
    bad.write_bytes(b"not a gltf")
    r = subprocess.run([str(MOTUS), "live", "--audio", str(AUDIO), "--realtime", "--vmc", "127.0.0.1:9",
                        "--model", str(model()), "--avatar", str(bad)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert str(bad) in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr




def test_hotkeys_config_checked_against_the_model(tmp_path):
    """--hotkeys: a name the model lacks fails at start, one line naming the file and binding;
    a good config runs (no device plugged in is fine)."""
    bad = tmp_path / "keys.json"
    bad.write_text(json.dumps({"bindings": [{"device": "streamdeck", "key": 0, "emotion": "neutral"},
                                            {"device": "gamepad", "button": 2, "emotion": "no_such_mood"}]}))
    r = subprocess.run([str(MOTUS), "live", "--audio", str(AUDIO), "--realtime", "--model", str(model()),
                        "--hotkeys", str(bad)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "binding 1" in err[0] and "no_such_mood" in err[0], r.stderr
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"bindings": [{"device": "gamepad", "button": 1, "guidance_step": 0.5}]}))
    a, rate = sf.read(str(AUDIO), dtype="float32")
    wav = tmp_path / "one_second.wav"
    sf.write(str(wav), a[:rate], rate, subtype="PCM_16")
    r = subprocess.run([str(MOTUS), "live", "--audio", str(wav), "--realtime", "--model", str(model()),
                        "--hotkeys", str(good)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 hotkey bindings" in r.stdout + r.stderr


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def write_vrm(path, bones):
    """bones: list of dicts {name, parent (index or -1), translation (3), rotation (x, y, z, w)}
    in parent-before-child order, names as Unity HumanBodyBones."""
    nodes, world = [], []
    for i, b in enumerate(bones):
        m = np.eye(4)
        m[:3, :3] = _quat_matrix(b["rotation"])
        m[:3, 3] = b["translation"]
        world.append(m if b["parent"] < 0 else world[b["parent"]] @ m)
        nodes.append({"name": "J_" + b["name"], "translation": [float(v) for v in b["translation"]],
                      "rotation": [float(v) for v in b["rotation"]]})
        if b["parent"] >= 0:
            nodes[b["parent"]].setdefault("children", []).append(i)
    pos, joints, weights, idx, ibm = [], [], [], [], []
    for i, w in enumerate(world):
        c = w[:3, 3]
        base = len(pos)
        pos += [c, c + [0.02, 0, 0], c + [0, 0.02, 0]]
        joints += [[i, 0, 0, 0]] * 3
        weights += [[1.0, 0, 0, 0]] * 3
        idx += [base, base + 1, base + 2]
        ibm.append(np.linalg.inv(w).T.reshape(-1))  # column-major
    pos = np.asarray(pos, np.float32)
    blobs = [pos.tobytes(), np.asarray(joints, np.uint16).tobytes(), np.asarray(weights, np.float32).tobytes(),
             np.asarray(idx, np.uint32).tobytes(), np.asarray(ibm, np.float32).tobytes()]
    views, offset, binary = [], 0, b""
    for blob in blobs:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob)})
        binary += blob + b"\0" * (-len(blob) % 4)
        offset = len(binary)
    n = len(pos)
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
         "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
        {"bufferView": 1, "componentType": 5123, "count": n, "type": "VEC4"},
        {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC4"},
        {"bufferView": 3, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        {"bufferView": 4, "componentType": 5126, "count": len(world), "type": "MAT4"},
    ]
    body = len(nodes)
    nodes.append({"name": "Body", "mesh": 0, "skin": 0})
    human = {}
    for i, b in enumerate(bones):
        key = b["name"][0].lower() + b["name"][1:]
        for side in ("left", "right"):  # VRM 1.0 thumbs are one joint further in than Unity's
            if key == side + "ThumbProximal":
                key = side + "ThumbMetacarpal"
            elif key == side + "ThumbIntermediate":
                key = side + "ThumbProximal"
        human[key] = {"node": i}
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, body]}], "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2},
                                    "indices": 3, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.3, 0.3, 1.0]}}],
        "skins": [{"joints": list(range(len(world))), "inverseBindMatrices": 4}],
        "accessors": accessors, "bufferViews": views, "buffers": [{"byteLength": len(binary)}],
        "extensionsUsed": ["VRMC_vrm"],
        "extensions": {"VRMC_vrm": {"specVersion": "1.0", "humanoid": {"humanBones": human}}},
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(binary), b"BIN\0") + binary)
