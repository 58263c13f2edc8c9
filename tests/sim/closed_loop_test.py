#!/usr/bin/env python3
"""Closed loop with three processes on loopback: robot_sim (lockstep clock), vision_server
--source sim://, control_client --robot sim:// --lockstep. Scenarios:
  easy         a fixed easy placement: the simulator's judge says GRASPED, both exit 0
  physics      the same placement with robot_sim --physics mujoco: the robot walks under
               physics, holds the box by friction (the judge's "held", never an attach) for
               2 s after DONE: GRASPED, both exit 0
  unreachable  the box on a table too high for the arm: the behaviour ends UNREACHABLE
               standing in front of it, the judge agrees, the gripper never closed
  kill_vision  the vision server is killed (SIGKILL) while the robot walks (continuous
               walking, steps queued ahead): no step starts
               later than the behaviour's freshness limit after the simulator saw the camera
               client go, the step in progress finishes, and the run ends cleanly (LOST)
  restart_vision  the vision server is killed (SIGKILL) after the robot's second step and
               restarted on the same port 1.5 s later: no step starts while it is down
               (beyond the freshness limit), the control client reconnects, the simulator
               sees a new camera client, and the run resumes to GRASPED
  secured      the easy placement with every link on TLS with client certificates and
               tokens bound to roles (robot_sim takes a control client and a vision server,
               the vision server a control client): GRASPED; and before it, a control
               client that presents the vision server's token to robot_sim is refused,
               says so at error level, and never moves the robot
  two_machines the secured setup on two machines: robot_sim and the vision server in one
               network namespace, the control client in another, joined by a veth pair;
               the servers bound to their veth address, TLS verified against that IP in
               the certificate, the tokens required (a client without one is refused),
               and the observations through the fault proxy (delay, jitter, fragments,
               connections reset mid-stream): GRASPED; prints the observations' latency
               and the frames lost. Needs root and iproute2 (exit 77, skipped, without);
               the namespaces are removed whatever happens.
Usage: closed_loop_test.py BUILD_DIR SCENARIO
"""
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

FRESHNESS_S = 0.3  # behaviour.freshness_s of the default configuration
TICK_S = 0.01


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def wait_port(log_path, proc, name, timeout=20.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if proc.poll() is not None:
            fail(f"{name} exited early with {proc.returncode}; log:\n" + open(log_path).read())
        m = re.search(r"listening on [0-9.]+:([0-9]+)", open(log_path).read())
        if m:
            return int(m.group(1))
        time.sleep(0.05)
    fail(f"{name} did not start listening")


def events(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


class Machines:
    """Two network namespaces joined by a veth pair: the robot's machine (robot_sim, the
    vision server, the fault proxy) at .1 and the operator's (the control client) at .2."""

    def __init__(self):
        tag = os.getpid() % 100000
        self.robot_ns, self.client_ns = f"vgr{tag}", f"vgc{tag}"
        subnet = 1 + os.getpid() % 250
        self.robot_ip, self.client_ip = f"10.231.{subnet}.1", f"10.231.{subnet}.2"
        self.made = []
        try:
            for ns in (self.robot_ns, self.client_ns):
                self.ip("netns", "add", ns)
                self.made.append(ns)
                self.ip("-n", ns, "link", "set", "lo", "up")
            self.ip("link", "add", f"{self.robot_ns}a", "netns", self.robot_ns, "type", "veth",
                    "peer", "name", f"{self.client_ns}b", "netns", self.client_ns)
            for ns, dev, addr in ((self.robot_ns, f"{self.robot_ns}a", self.robot_ip),
                                  (self.client_ns, f"{self.client_ns}b", self.client_ip)):
                self.ip("-n", ns, "addr", "add", addr + "/30", "dev", dev)
                self.ip("-n", ns, "link", "set", dev, "up")
        except BaseException:
            self.remove()
            raise

    @staticmethod
    def ip(*args):
        r = subprocess.run(["ip", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            raise RuntimeError("ip " + " ".join(args) + ": " + r.stdout.strip())

    def on_robot(self, cmd):
        return ["ip", "netns", "exec", self.robot_ns] + cmd

    def on_client(self, cmd):
        return ["ip", "netns", "exec", self.client_ns] + cmd

    def remove(self):
        for ns in self.made:  # deleting a namespace deletes its end of the veth pair, and the pair
            subprocess.run(["ip", "netns", "del", ns], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.made = []


def main():
    build, scenario = sys.argv[1], sys.argv[2]
    machines = None
    if scenario == "two_machines":
        if os.geteuid() != 0 or shutil.which("ip") is None:
            print("SKIP: two_machines needs root and iproute2 (network namespaces)")
            sys.exit(77)
        try:
            machines = Machines()
        except RuntimeError as e:
            print(f"SKIP: no network namespaces here: {e}")
            sys.exit(77)
    try:
        run(build, scenario, machines)
    finally:
        if machines:
            machines.remove()


def run(build, scenario, machines):
    work = tempfile.mkdtemp(prefix=f"vgrasp-closed-loop-{scenario}-")
    host = machines.robot_ip if machines else "127.0.0.1"
    on_robot = machines.on_robot if machines else (lambda cmd: cmd)
    on_client = machines.on_client if machines else (lambda cmd: cmd)
    sim_args = {"easy": ["--distance", "1.0", "--bearing-deg", "10"],
                "physics": ["--distance", "1.0", "--bearing-deg", "10", "--physics", "mujoco"],
                "secured": ["--distance", "1.0", "--bearing-deg", "10"],
                "two_machines": ["--distance", "1.0", "--bearing-deg", "10"],
                "unreachable": ["--distance", "1.0", "--bearing-deg", "0", "--table-height", "1.05"],
                "kill_vision": ["--distance", "2.0", "--bearing-deg", "0"],
                "restart_vision": ["--distance", "1.3", "--bearing-deg", "5"]}[scenario]
    ev_path = os.path.join(work, "events.jsonl")
    logs = {n: open(os.path.join(work, n + ".log"), "w") for n in ("sim", "vision", "client")}
    # secured: a test PKI and one token per role; every server requires both.
    sim_sec, vision_sec, vision_src_sec, client_sec, robot_sec = [], [], [], [], []
    secured = scenario in ("secured", "two_machines")
    if secured:
        here = os.path.dirname(os.path.abspath(__file__))
        pki = os.path.join(work, "pki")
        # The server certificate names the robot machine's address (two_machines): the
        # clients verify it against the IP they connect to.
        subprocess.run([os.path.join(here, "..", "..", "scripts", "make-certs"), pki] + ([host] if machines else []),
                       check=True, stdout=subprocess.DEVNULL)
        tok = {}
        for role in ("control_client", "vision_server"):
            tok[role] = os.path.join(work, role + ".token")
            with open(tok[role], "w") as f:
                f.write(os.urandom(24).hex() + "\n")
            os.chmod(tok[role], 0o600)
        server_tls = ["--tls-cert", f"{pki}/server.pem", "--tls-key", f"{pki}/server.key",
                      "--tls-client-ca", f"{pki}/ca.pem", "--tls-require-client-cert"]
        sim_sec = server_tls + ["--auth-token-file", f"control_client={tok['control_client']}",
                                "--auth-token-file", f"vision_server={tok['vision_server']}"]
        vision_sec = server_tls + ["--auth-token-file", f"control_client={tok['control_client']}"]
        client_files = lambda p: [f"--{p}tls-ca", f"{pki}/ca.pem", f"--{p}tls-cert", f"{pki}/client.pem",
                                  f"--{p}tls-key", f"{pki}/client.key"]
        vision_src_sec = client_files("source-") + ["--source-auth-token-file", tok["vision_server"]]
        client_sec = client_files("") + ["--auth-token-file", tok["control_client"]]
        robot_sec = client_files("robot-") + ["--robot-auth-token-file", tok["control_client"]]
    bind = ["--bind", host] if machines else []
    sim = subprocess.Popen(on_robot([f"{build}/sim/robot_sim", "--clock", "lockstep", "--port", "0", "--event-log", ev_path,
                                     "--report", work, "--exit-on-outcome", "--linger", "0.5", "--time-limit", "120"]
                                    + bind + sim_args + sim_sec),
                           stdout=logs["sim"], stderr=subprocess.STDOUT)
    procs = [sim]
    try:
        sim_port = wait_port(os.path.join(work, "sim.log"), sim, "robot_sim")
        # A fixed port, so a restarted vision server is where the control client looks for it.
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            fixed_port = s.getsockname()[1]
        vision_cmd = on_robot([f"{build}/vision_server/vision_server", "--source", f"sim://{host}:{sim_port}",
                               "--port", str(fixed_port if scenario == "restart_vision" else 0), "--marker-side", "0.05"]
                              + bind + vision_sec + vision_src_sec)
        vision = subprocess.Popen(vision_cmd, stdout=logs["vision"], stderr=subprocess.STDOUT)
        procs.append(vision)
        vision_port = wait_port(os.path.join(work, "vision.log"), vision, "vision_server")
        # two_machines: the observations cross the fault proxy on the robot's machine, which
        # delays each piece 15 +- 10 ms, splits the stream into pieces of up to 700 bytes and
        # resets each connection after 60-120 kB (a flaky link: the client reconnects).
        proxy = None
        if machines:
            logs["proxy"] = open(os.path.join(work, "proxy.log"), "w")
            proxy = subprocess.Popen(on_robot([f"{build}/tests/fault_proxy", "--listen", f"{host}:0",
                                               "--upstream", f"{host}:{vision_port}", "--delay-ms", "15",
                                               "--jitter-ms", "10", "--chunk-max", "700",
                                               "--cut-min-bytes", "60000", "--cut-max-bytes", "120000"]),
                                     stdout=logs["proxy"], stderr=subprocess.STDOUT)
            procs.append(proxy)
            vision_port = wait_port(os.path.join(work, "proxy.log"), proxy, "fault_proxy")
        # kill_vision walks continuously: two steps queued at a time, so only the behaviour's
        # freshness check (not the lack of a new plan) can stop the robot.
        config = os.path.join(work, "client.yaml")
        with open(config, "w") as f:
            f.write("walking:\n  mode: %s\n" % ("continuous" if scenario == "kill_vision" else "single_step"))
        if machines:
            # From the other machine, a client without a token is refused by both servers.
            tokenless = subprocess.run(
                on_client([f"{build}/control_client/control_client", "--server", f"{host}:{vision_port}",
                           "--robot", f"sim://{host}:{sim_port}", "--duration", "2", "--quiet-observations"]
                          + client_files("") + client_files("robot-")),
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=30)
            if tokenless.stdout.count("authentication required: Hello carries no auth_token") < 2:
                fail("a client without a token was not refused by both servers:\n" + tokenless.stdout)
            if any(e["kind"] == "master_connected" for e in events(ev_path)):
                fail("the client without a token became the robot's master")
        if secured:
            # The vision server's token does not make its holder the robot's master.
            pretender = subprocess.run(
                on_client([f"{build}/control_client/control_client", "--server", f"{host}:{vision_port}",
                           "--robot", f"sim://{host}:{sim_port}", "--duration", "2", "--quiet-observations"]
                          + client_sec + client_files("robot-") + ["--robot-auth-token-file", tok["vision_server"]]),
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=30)
            if "refused by the server: UNAUTHENTICATED: authentication failed: this auth_token is for role " \
               "vision_server, the Hello says control_client" not in pretender.stdout:
                fail("a control client with the vision server's token was not refused loudly:\n" + pretender.stdout)
            if "[error]" not in pretender.stdout:
                fail("the refusal was not logged at error level")
            if any(e["kind"] == "master_connected" for e in events(ev_path)):
                fail("the pretender became the robot's master")
        client = subprocess.Popen(on_client([f"{build}/control_client/control_client", "--config", config,
                                             "--server", f"{host}:{vision_port}",
                                             "--robot", f"sim://{host}:{sim_port}", "--lockstep", "--exit-when-done",
                                             "--print-all" if machines else "--quiet-observations",
                                             "--run-log", os.path.join(work, "run_log.jsonl")]
                                            + client_sec + robot_sec),
                                  stdout=logs["client"], stderr=subprocess.STDOUT)
        procs.append(client)

        if scenario == "kill_vision":
            deadline = time.time() + 60
            while sum(e["kind"] == "step_started" for e in events(ev_path)) < 3:
                if time.time() > deadline or client.poll() is not None:
                    fail("the robot did not start walking")
                time.sleep(0.01)
            vision.send_signal(signal.SIGKILL)
            vision.wait()
        t_restart_wall = None
        if scenario == "restart_vision":
            deadline = time.time() + 60
            while sum(e["kind"] == "step_started" for e in events(ev_path)) < 2:
                if time.time() > deadline or client.poll() is not None:
                    fail("the robot did not start walking")
                time.sleep(0.01)
            vision.send_signal(signal.SIGKILL)
            vision.wait()
            time.sleep(1.5)
            logs["vision2"] = open(os.path.join(work, "vision2.log"), "w")
            vision = subprocess.Popen(vision_cmd, stdout=logs["vision2"], stderr=subprocess.STDOUT)
            procs.append(vision)
            wait_port(os.path.join(work, "vision2.log"), vision, "restarted vision_server")
            t_restart_wall = time.time()

        try:
            client_rc = client.wait(timeout=240)
        except subprocess.TimeoutExpired:
            fail("control_client did not finish within 240 s (hang)")
        try:
            sim_rc = sim.wait(timeout=20)
        except subprocess.TimeoutExpired:
            fail("robot_sim did not exit after the outcome")
        outcome = json.load(open(os.path.join(work, "outcome.json")))
        ev = events(ev_path)
        print(f"outcome: {outcome['outcome']}: {outcome['detail']} (t={outcome['t_s']:.2f} s, {outcome['steps']} steps)")
        print(f"control_client exit {client_rc}, robot_sim exit {sim_rc}; files in {work}")

        if scenario == "restart_vision":
            # In event order: the first disconnect, then a connect after it (the lockstep
            # client holds the clock while the vision server is down, so the times may be equal).
            kinds = [(e["kind"], e["t"]) for e in ev]
            i_gone = next((i for i, (k, _) in enumerate(kinds) if k == "camera_disconnected"), None)
            gone = [kinds[i_gone][1]] if i_gone is not None else []
            back = [t for k, t in kinds[i_gone + 1:] if k == "camera_connected"] if i_gone is not None else []
            if not gone or not back:
                fail("the simulator must see the camera client go and a new one come")
            held = [e for e in ev if e["kind"] == "step_started" and gone[0] + FRESHNESS_S + 2 * TICK_S < e["t"] < back[0]]
            if held:
                fail(f"a step started at t={held[0]['t']:.2f} s while the vision server was down")
            client_log = open(os.path.join(work, "client.log")).read()
            if sum("connected to" in l and "VISION_SERVER" in l for l in client_log.splitlines()) < 2:
                fail("the control client did not report reconnecting")
            if outcome["outcome"] != "grasped":
                fail("expected the run to resume and the grasp to succeed after the restart")
            print(f"vision server gone at t={gone[0]:.2f} s, back at t={back[0]:.2f} s (robot time); grasped")
        elif scenario == "two_machines":
            if outcome["outcome"] != "grasped" or client_rc != 0 or sim_rc != 0:
                fail("expected the grasp to succeed across the two machines, both processes exiting 0")
            proxy.send_signal(signal.SIGTERM)
            proxy.wait(timeout=10)
            logs["proxy"].flush()
            stats = re.search(r"(\d+) connections accepted, (\d+) reset mid-stream", open(os.path.join(work, "proxy.log")).read())
            if not stats or int(stats.group(2)) < 1:
                fail("the fault proxy reset no connection: the run did not see the flaky link")
            client_log = open(os.path.join(work, "client.log")).read()
            # The control client reaches robot_sim directly over the veth, the vision server
            # through the proxy (which connects from the robot's own address).
            for name, peer in (("sim", machines.client_ip), ("vision", host)):
                if not re.search(re.escape(peer) + r":\d+ connected: control_client .*TLSv1.*peer certificate CN=",
                                 open(os.path.join(work, name + ".log")).read()):
                    fail(f"{name}: no TLS session with a client certificate from the control client ({peer})")
            m = re.search(r"shutting down \(behaviour ended\): (\d+) observations.*?(\d+) connections", client_log)
            if not m:
                fail("no observation summary in the control client's log")
            received, connections = int(m.group(1)), int(m.group(2))
            if connections < 2:
                fail(f"the control client connected {connections} time(s) to the vision server; the proxy reset "
                     f"{stats.group(2)} connection(s)")
            latency = sorted(float(x) for x in re.findall(r"  latency (-?[0-9.]+) ms", client_log))
            if not latency:
                fail("no observation latency in the control client's log")
            frames = int(round(outcome["t_s"] * 30.0))  # robot_sim's camera: 30 Hz of simulated time
            print(f"two machines ({host} and {machines.client_ip}, TLS + tokens, fault proxy): {received} observations "
                  f"of about {frames} frames ({max(0, frames - received)} lost), {connections} connections to the "
                  f"vision server ({stats.group(2)} reset by the proxy); latency capture to arrival median "
                  f"{latency[len(latency) // 2]:.1f} ms, p95 {latency[int(0.95 * (len(latency) - 1))]:.1f} ms, "
                  f"max {latency[-1]:.1f} ms")
        elif scenario in ("easy", "secured"):
            if outcome["outcome"] != "grasped":
                fail("expected the grasp to succeed")
            if client_rc != 0 or sim_rc != 0:
                fail("both processes must exit 0 on success")
            if outcome["grasp_error_m"] > 0.015:
                fail(f"grasp error {outcome['grasp_error_m']} m above the judge's tolerance")
            if scenario == "secured":
                for name in ("sim", "vision"):
                    log = open(os.path.join(work, name + ".log")).read()
                    if "TLSv1" not in log or "peer certificate CN=" not in log:
                        fail(f"{name}: no TLS session with a client certificate in its log")
        elif scenario == "physics":
            if outcome["outcome"] != "grasped":
                fail("expected the grasp to succeed under physics")
            if client_rc != 0 or sim_rc != 0:
                fail("both processes must exit 0 on success")
            if not any(e["kind"] == "held" for e in ev) or any(e["kind"] == "attached" for e in ev):
                fail("under physics the box is held by friction, never attached")
            print(f"physics: {outcome['detail']} after {outcome['steps']} steps, {outcome['t_s']:.1f} s")
        elif scenario == "unreachable":
            if outcome["outcome"] != "unreachable":
                fail("expected a clean 'unreachable' outcome")
            if any(e["kind"] == "attached" for e in ev):
                fail("the gripper closed on an unreachable box")
            if outcome["final_distance_m"] > 0.8:
                fail(f"the robot should stand in front of the box, it is {outcome['final_distance_m']:.2f} m away")
            if client_rc == 0:
                fail("control_client must not report success")
        else:
            gone = [e["t"] for e in ev if e["kind"] == "camera_disconnected"]
            if not gone:
                fail("the simulator never saw the camera client disconnect")
            t_gone = gone[0]
            late = [e for e in ev if e["kind"] == "step_started" and e["t"] > t_gone + FRESHNESS_S + 2 * TICK_S]
            if late:
                fail(f"a step started at t={late[0]['t']:.2f} s, after the vision server died at t={t_gone:.2f} s")
            started = sum(e["kind"] == "step_started" for e in ev)
            done = sum(e["kind"] == "step_done" for e in ev)
            if done != started:
                fail(f"{started} steps started but {done} finished: the step in progress must finish")
            if outcome["outcome"] not in ("lost_target", "unreachable"):
                fail("expected the run to end cleanly as lost_target (or unreachable)")
            print(f"vision server died at t={t_gone:.2f} s; last step started at "
                  f"t={max(e['t'] for e in ev if e['kind'] == 'step_started'):.2f} s")
        print("PASS")
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()


if __name__ == "__main__":
    main()
