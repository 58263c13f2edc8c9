#!/usr/bin/env python3
"""`inspect record` survives SIGINT and SIGTERM without losing what it received: the
recording is flushed per message, so after the signal the file holds exactly the
number of messages the tool reports, each a complete delimited Envelope, with no
partial tail. Usage: record_signal_test.py BUILD_DIR"""
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

build = sys.argv[1]
sys.path.insert(0, os.path.join(build, "proto", "python"))
from vgrasp.v1 import vgrasp_pb2  # noqa: E402


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def read_delimited(data):
    """Complete messages and the offset where parsing stopped."""
    out, i = [], 0
    while i < len(data):
        n, shift, j = 0, 0, i
        while True:
            if j >= len(data):
                return out, i
            b = data[j]
            n |= (b & 0x7F) << shift
            j += 1
            if not b & 0x80:
                break
            shift += 7
        if j + n > len(data):
            return out, i
        e = vgrasp_pb2.Envelope()
        e.ParseFromString(data[j:j + n])
        out.append(e)
        i = j + n
    return out, i


work = tempfile.mkdtemp(prefix="vgrasp-record-signal-")
vlog = open(os.path.join(work, "vision.log"), "w")
server = subprocess.Popen([f"{build}/vision_server/vision_server", "--source", "synthetic", "--port", "0"],
                          stdout=vlog, stderr=subprocess.STDOUT)
try:
    port = None
    deadline = time.time() + 20
    while port is None and time.time() < deadline:
        m = re.search(r"listening on [0-9.]+:([0-9]+)", open(os.path.join(work, "vision.log")).read())
        port = int(m.group(1)) if m else None
        time.sleep(0.05)
    if port is None:
        fail("vision_server did not start")
    for sig in (signal.SIGINT, signal.SIGTERM):
        path = os.path.join(work, f"rec_{sig.name}.bin")
        rec = subprocess.Popen([f"{build}/inspect/inspect", "--server", f"127.0.0.1:{port}", "record", path],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # Wait (bounded) until messages are on disk, then interrupt.
        deadline = time.time() + 10
        while (not os.path.exists(path) or os.path.getsize(path) < 20000) and time.time() < deadline:
            time.sleep(0.02)
        rec.send_signal(sig)
        try:
            _, err = rec.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            fail(f"inspect record did not exit after {sig.name}")
        if rec.returncode != 0:
            fail(f"inspect record exited {rec.returncode} after {sig.name}: {err}")
        m = re.search(r"recorded ([0-9]+) messages \(([0-9]+) bytes\)", err)
        if not m:
            fail(f"no summary after {sig.name}: {err}")
        n, nbytes = int(m.group(1)), int(m.group(2))
        data = open(path, "rb").read()
        msgs, end = read_delimited(data)
        if end != len(data):
            fail(f"{sig.name}: {len(data) - end} bytes of a partial message at the end of the recording")
        if len(msgs) != n or len(data) != nbytes:
            fail(f"{sig.name}: the tool reported {n} messages / {nbytes} bytes, the file holds {len(msgs)} / {len(data)}")
        if n < 10 or not any(e.HasField("marker_observation") for e in msgs):
            fail(f"{sig.name}: only {n} messages recorded")
        print(f"{sig.name}: {n} messages, {nbytes} bytes, all complete")
    print("PASS")
finally:
    server.kill()
    server.wait()
