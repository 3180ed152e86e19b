"""`motus live --vmc` against python-osc on loopback: every datagram decodes as an OSC bundle,
only i/f/s arguments, every canonical bone by its Unity name, unit quaternions, one
/VMC/Ext/T per frame."""
import json
import math
import os
import pathlib
import socket
import subprocess

import pytest
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_message import OscMessage

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("MOTUS_BUILD", ROOT / "build"))
MOTUS = BUILD / "bin" / "motus"
AUDIO = ROOT / "assets" / "samples" / "beat2_scott_excerpt.wav"
BONES = [b["name"] for b in json.loads((ROOT / "assets/skeleton/canonical.json").read_text())["bones"]]


def live_available():
    if not MOTUS.exists():
        return False
    r = subprocess.run([str(MOTUS), "live", "--help"], capture_output=True, text=True)
    return r.returncode == 0 and "--vmc" in r.stdout


def messages(packet):
    assert OscBundle.dgram_is_bundle(packet)
    stack = [OscBundle(packet)]
    while stack:
        for item in stack.pop():
            if isinstance(item, OscBundle):
                stack.append(item)
            else:
                yield item


@pytest.mark.skipif(not live_available(), reason="motus live --vmc is not built yet")
def test_live_stream_decodes(tmp_path):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(30.0)
    port = rx.getsockname()[1]
    proc = subprocess.Popen([str(MOTUS), "live", "--audio", str(AUDIO), "--realtime", "--vmc", f"127.0.0.1:{port}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    frames, bones_in_frame, sizes = [], set(), []
    try:
        while len(frames) < 60:
            packet, _ = rx.recvfrom(65536)
            sizes.append(len(packet))
            for m in messages(packet):
                assert isinstance(m, OscMessage)
                for p in m.params:
                    assert isinstance(p, (int, float, str)), (m.address, p)
                if m.address in ("/VMC/Ext/Bone/Pos", "/VMC/Ext/Root/Pos"):
                    name, *vals = m.params
                    assert isinstance(name, str) and len(vals) == 7
                    assert all(isinstance(v, float) and math.isfinite(v) for v in vals)
                    assert abs(math.sqrt(sum(v * v for v in vals[3:])) - 1.0) < 1e-4, name
                    if m.address == "/VMC/Ext/Bone/Pos":
                        bones_in_frame.add(name)
                    else:
                        assert name == "root"
                elif m.address == "/VMC/Ext/OK":
                    assert m.params == [1]
                elif m.address == "/VMC/Ext/T":
                    assert len(m.params) == 1 and isinstance(m.params[0], float)
                    frames.append((m.params[0], bones_in_frame))
                    bones_in_frame = set()
                else:
                    pytest.fail(f"unexpected address {m.address}")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        rx.close()
    assert max(sizes) <= 1200
    for t, bones in frames[1:]:
        assert bones == set(BONES)
    times = [t for t, _ in frames]
    assert all(b > a for a, b in zip(times, times[1:])), "one /VMC/Ext/T per frame, increasing"
