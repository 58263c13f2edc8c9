#!/usr/bin/env python3
"""dds_bridge with real processes on one DDS domain, kept on the loopback interface by
Cyclone's own configuration (no multicast, unicast discovery on 127.0.0.1):

* three vision servers (synthetic sources), two bridges (one serves robots r1 and r2,
  the other r3), one subscriber (dds_tool, written against the ROS 2 IDL types only):
  all three marker_pose streams arrive under their own namespaces and optical frames,
  fresh, with the ROS 2 type names; r1's camera images arrive as JPEGs;
* SIGKILL of the second vision server: the liveliness of r2's topics lapses, r1's and
  r3's stay alive and keep streaming;
* a DDS SetTarget reaches the right vision server (its log and the CommandResult say
  so, the other servers' logs do not); a wrong command token and a bridge without a
  token are refused with the reason;
* a control client's observer port: its behaviour, joint states and tf reach DDS, and a
  DDS `hold` puts the behaviour in HELD.
Usage: dds_bridge_test.py BUILD_DIR
Debugging: DDS_TEST_HOLD=S keeps the processes up S seconds after a failure (the domain
and configuration are printed); DDS_TEST_TRACE=1 makes Cyclone trace discovery into the
test's folder."""
import atexit
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

build = sys.argv[1]
VS = os.path.join(build, "vision_server", "vision_server")
BRIDGE = os.path.join(build, "dds_bridge", "dds_bridge")
TOOL = os.path.join(build, "dds_bridge", "dds_tool")
CC = os.path.join(build, "control_client", "control_client")
tmp = tempfile.mkdtemp(prefix="dds_bridge_test_")
domain = str(100 + os.getpid() % 100)
config = os.path.join(tmp, "cyclonedds.xml")
with open(config, "w") as f:
    f.write("<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
            "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
            "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
            "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>" +
            ("<Tracing><Category>discovery,data</Category><OutputFile>%s/trace-${CYCLONEDDS_PID}.log</OutputFile></Tracing>" % tmp
             if os.environ.get("DDS_TEST_TRACE") else "") +
            "</Domain></CycloneDDS>")
dds = ["--domain", domain, "--dds-config", "file://" + config]
procs = []


@atexit.register
def stop_all():
    """Every process this test started ends with it, whatever ended the test."""
    for p in procs:
        if p.poll() is None:
            p.kill()


def fail(msg):
    print("FAIL: " + msg, flush=True)
    if os.environ.get("DDS_TEST_HOLD"):  # debugging: leave the processes up for a while
        print("holding: domain %s, config %s" % (domain, config), flush=True)
        time.sleep(float(os.environ["DDS_TEST_HOLD"]))
    for p in procs:
        if p.poll() is None:
            p.kill()
    for name in sorted(os.listdir(tmp)):
        if name.endswith(".log"):
            print("---- " + name)
            with open(os.path.join(tmp, name)) as f:
                print(f.read()[-3000:])
    sys.exit(1)


def start(name, args):
    log = open(os.path.join(tmp, name + ".log"), "w")
    p = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT)
    procs.append(p)
    return p


def read(name):
    with open(os.path.join(tmp, name + ".log")) as f:
        return f.read()


def wait_for(name, pattern, timeout=20.0):
    end = time.time() + timeout
    while time.time() < end:
        m = re.search(pattern, read(name))
        if m:
            return m
        time.sleep(0.05)
    fail("%s: no '%s' within %.0f s" % (name, pattern, timeout))


def token(name, text):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(text + "\n")
    os.chmod(path, 0o600)
    return path


def lines(name):
    out = []
    for line in read(name).splitlines():
        if line.startswith("{"):
            out.append(json.loads(line))
    return out


upstream_token = token("upstream.token", "upstream-token-0123456789abcdef")
command_token = token("command.token", "command-token-0123456789abcdef")

# Three vision servers; the first requires the bridge's token for the operator role.
ports = []
for i in (1, 2, 3):
    args = [VS, "--source", "synthetic", "--port", "0", "--fps", "30", "--seed", str(i), "--name", "vs%d" % i]
    if i == 1:
        args += ["--auth-token-file", "operator=" + upstream_token]
    start("vs%d" % i, args)
for i in (1, 2, 3):
    ports.append(wait_for("vs%d" % i, r"listening on 127\.0\.0\.1:(\d+)").group(1))

start("bridge_a", [BRIDGE, "--camera", "r1/head=127.0.0.1:" + ports[0], "--camera", "r2/head=127.0.0.1:" + ports[1],
                   "--auth-token-file", upstream_token, "--command-token-file", command_token,
                   "--liveliness-ms", "1000", "--image-rate-hz", "5", "--image-max-width", "320"] + dds)
start("bridge_b", [BRIDGE, "--camera", "r3/head=127.0.0.1:" + ports[2], "--liveliness-ms", "1000"] + dds)
wait_for("bridge_a", "dds_bridge: ready")
wait_for("bridge_b", "dds_bridge: ready")
topics = ["rt/r%d/head/marker_pose" % i for i in (1, 2, 3)]
image_topic = "rt/r1/head/image_raw/compressed"
echo = start("echo", [TOOL] + dds + ["echo", "--duration", "30", "--topic", image_topic] +
             sum((["--topic", t] for t in topics), []))


def poses(topic):
    return [l for l in lines("echo") if l.get("topic") == topic and "pose" in l]


end = time.time() + 20
def images():
    return [l for l in lines("echo") if l.get("topic") == image_topic and "event" not in l]


while time.time() < end and not (all(len(poses(t)) >= 10 for t in topics) and len(images()) >= 3):
    time.sleep(0.1)
for i, t in enumerate(topics, 1):
    got = poses(t)
    if len(got) < 10:
        fail("%s: %d poses within 20 s (expected 10 or more)" % (t, len(got)))
    if any(p["header"]["frame_id"] != "r%d/head_optical_frame" % i for p in got):
        fail("%s: frame ids %s" % (t, sorted({p["header"]["frame_id"] for p in got})))
    if any(p["type"] != "geometry_msgs::msg::dds_::PoseStamped_" for p in got):
        fail("%s: type %s" % (t, got[0]["type"]))
    ages = sorted(p["header"]["age_s"] for p in got)
    if not (0 <= ages[len(ages) // 2] < 0.5):
        fail("%s: median age of the stamps %.3f s (capture time on this clock expected)" % (t, ages[len(ages) // 2]))
    z = [p["pose"]["position"][2] for p in got]
    if not all(0.2 < v < 5.0 for v in z):
        fail("%s: marker distances %s" % (t, z[:5]))
jpegs = images()
if len(jpegs) < 3 or not all(i["jpeg_signature"] and i["format"] == "jpeg" for i in jpegs) or \
        any(i["header"]["frame_id"] != "r1/head_optical_frame" for i in jpegs):
    fail("%s: %s" % (image_topic, jpegs[:3]))
print("three streams: %s poses; %d JPEG images on %s" % ([len(poses(t)) for t in topics], len(jpegs), image_topic))

# SIGKILL the second vision server: only r2's liveliness lapses.
kill_ns = time.time_ns()
procs[1].send_signal(signal.SIGKILL)
time.sleep(3.0)
events = [l for l in lines("echo") if l.get("event") == "liveliness" and l["time_ns"] > kill_ns]
r2 = [e for e in events if e["topic"] == topics[1]]
if not r2 or r2[-1]["alive"] != 0 or r2[-1]["not_alive"] < 1:
    fail("r2's marker_pose: liveliness after the kill %s (expected alive 0)" % r2)
lapse_s = (r2[0]["time_ns"] - kill_ns) * 1e-9
others = [e for e in events if e["topic"] != topics[1]]
if others:
    fail("liveliness changed for other cameras after killing r2's server: %s" % others)
for t in (topics[0], topics[2]):
    late = [p for p in poses(t) if p["receive_time_ns"] > kill_ns + 2_000_000_000]
    if len(late) < 10:
        fail("%s: %d poses in the second after the kill (expected it to keep streaming)" % (t, len(late)))
print("r2 killed: its liveliness lapsed after %.2f s; r1 and r3 kept streaming" % lapse_s)

# Type names, as `ros2 topic list -t` would show them.
listing = subprocess.run([TOOL] + dds + ["list", "--duration", "1.5"], capture_output=True, text=True, timeout=20).stdout
for want in ["rt/r1/head/marker_pose geometry_msgs::msg::dds_::PoseStamped_",
             "rt/r3/head/camera_info sensor_msgs::msg::dds_::CameraInfo_",
             "rt/r1/head/marker_pose_cov geometry_msgs::msg::dds_::PoseWithCovarianceStamped_",
             "rt/r3/head/marker vgrasp_msgs::msg::dds_::MarkerObservation_"]:
    if want not in listing:
        fail("dds_tool list lacks '%s':\n%s" % (want, listing))

# Commands from DDS.
def tool(args, timeout=20):
    return subprocess.run([TOOL] + dds + args, capture_output=True, text=True, timeout=timeout)


ok = tool(["set-target", "--ns", "r1/head", "--hsv", "0,12,110,255,60,255", "--token-file", command_token])
if ok.returncode != 0 or "hue 0..12" not in ok.stdout:
    fail("set-target through bridge_a: rc %d, %s %s" % (ok.returncode, ok.stdout, ok.stderr))
wait_for("vs1", r"SetTarget hsv: target range hue 0\.\.12", 5)
if "SetTarget" in read("vs3"):
    fail("vs3 got a SetTarget meant for r1")
wrong = tool(["set-target", "--ns", "r1/head", "--hsv", "0,13,110,255,60,255", "--token-file", upstream_token])
if wrong.returncode != 1 or "does not match" not in wrong.stdout:
    fail("a wrong command token: rc %d, %s %s" % (wrong.returncode, wrong.stdout, wrong.stderr))
ro = tool(["set-target", "--ns", "r3/head", "--pick", "320,240"])
if ro.returncode != 1 or "read only" not in ro.stdout:
    fail("a bridge without a token: rc %d, %s %s" % (ro.returncode, ro.stdout, ro.stderr))
if "SetTarget" in read("vs1").split("hue 0..12", 1)[1] or "SetTarget" in read("vs3"):
    fail("a refused command reached a vision server")
echo.terminate()
print("commands: forwarded to vs1 only; wrong token and read-only bridge refused")

# The control client's observer port, through a bridge.
start("cc", [CC, "--server", "127.0.0.1:" + ports[2], "--robot", "dry-run",
             "--observe-port", "0", "--robot-name", "r1", "--quiet-observations", "--duration", "40"])
cc_port = wait_for("cc", r"observer port 127\.0\.0\.1:(\d+)").group(1)
start("bridge_c", [BRIDGE, "--control", "r1=127.0.0.1:" + cc_port, "--camera", "r1/head=127.0.0.1:" + ports[0],
                   "--auth-token-file", upstream_token] + dds)
wait_for("bridge_c", "dds_bridge: ready")
start("echo_c", [TOOL] + dds + ["echo", "--duration", "20", "--topic", "rt/r1/behaviour", "--topic",
                                "rt/r1/joint_states", "--topic", "rt/tf"])


def samples(name):
    return [l for l in lines(name) if "event" not in l]  # not the liveliness lines


end = time.time() + 15
while time.time() < end:
    got = samples("echo_c")
    if {"rt/tf", "rt/r1/behaviour", "rt/r1/joint_states"} <= {l.get("topic") for l in got}:
        break
    time.sleep(0.1)
got = samples("echo_c")
behaviour = [l for l in got if l.get("topic") == "rt/r1/behaviour"]
joints = [l for l in got if l.get("topic") == "rt/r1/joint_states"]
tf = [l for l in got if l.get("topic") == "rt/tf"]
if not behaviour or not joints or not tf:
    fail("control client through DDS: %d behaviour, %d joint states, %d tf" % (len(behaviour), len(joints), len(tf)))
if joints[-1]["name"][:2] != ["neck_pan", "neck_tilt"]:
    fail("joint names %s" % joints[-1]["name"])
pairs = {(t["parent"], t["child"]) for m in tf for t in m["transforms"]}
if ("r1/odom", "r1/pelvis") not in pairs or ("r1/pelvis", "r1/head_optical_frame") not in pairs:
    fail("tf pairs %s" % pairs)
hold = tool(["command", "--robot", "r1", "hold", "--reason", "dds test"])
if hold.returncode != 0:
    fail("hold through DDS: rc %d, %s %s" % (hold.returncode, hold.stdout, hold.stderr))
end = time.time() + 5
while time.time() < end and not any(l.get("state") == "HELD" for l in lines("echo_c")):
    time.sleep(0.05)
held = [l for l in lines("echo_c") if l.get("state") == "HELD"]
if not held or "dds test" not in held[-1]["reason"]:
    fail("the behaviour topic never showed HELD (states %s)" % sorted({l.get("state") for l in lines("echo_c")}))
wait_for("cc", r"-> HELD: operator: dds test", 5)
print("control client: behaviour %s, %d joint states, tf %s; hold reached it" %
      (sorted({l["state"] for l in behaviour}), len(joints), sorted(pairs)))

for p in procs:
    if p.poll() is None:
        p.terminate()
for p in procs:
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
print("PASS")
