#!/usr/bin/env python3
"""Minimal vgrasp client in Python: proof that the protocol is usable outside C++.

Connects to a vision server, sends Hello, reads the varint-delimited Envelope
stream and prints each MarkerObservation. Needs Debian's python3-protobuf and
the bindings generated at build time (build/proto/python):

    python3 scripts/examples/python_client.py --server 127.0.0.1:7450 \
        --bindings build/proto/python --count 10
"""
import argparse
import socket
import sys


def read_varint(sock_file):
    shift, value = 0, 0
    for _ in range(10):
        b = sock_file.read(1)
        if not b:
            return None  # clean end of stream
        value |= (b[0] & 0x7F) << shift
        if not b[0] & 0x80:
            return value
        shift += 7
    raise ValueError("length prefix longer than 10 bytes")


def encode_varint(value):
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--server", default="127.0.0.1:7450", help="HOST:PORT")
    ap.add_argument("--bindings", default="build/proto/python", help="folder holding vgrasp/v1/vgrasp_pb2.py")
    ap.add_argument("--count", type=int, default=10, help="observations to print before exiting")
    ap.add_argument("--max-bytes", type=int, default=8 << 20, help="largest accepted message")
    args = ap.parse_args()

    sys.path.insert(0, args.bindings)
    from vgrasp.v1 import vgrasp_pb2 as pb  # noqa: E402

    host, port = args.server.rsplit(":", 1)
    sock = socket.create_connection((host, int(port)), timeout=10)
    hello = pb.Envelope()
    hello.hello.protocol_major = 1
    hello.hello.protocol_minor = 0
    hello.hello.role = pb.ROLE_INSPECTOR
    hello.hello.name = "python example client"
    hello.hello.software_version = "python_client.py"
    body = hello.SerializeToString()
    sock.sendall(encode_varint(len(body)) + body)

    stream = sock.makefile("rb")
    seen, last_seq = 0, 0
    while seen < args.count:
        length = read_varint(stream)
        if length is None:
            print("server closed the connection", file=sys.stderr)
            return 1
        if length > args.max_bytes:
            print(f"message of {length} bytes exceeds --max-bytes", file=sys.stderr)
            return 1
        data = stream.read(length)
        if len(data) != length:
            print("stream ended inside a message", file=sys.stderr)
            return 1
        env = pb.Envelope()
        env.ParseFromString(data)
        kind = env.WhichOneof("payload")
        if kind == "hello":
            print(f"hello from {env.hello.name} (protocol {env.hello.protocol_major}.{env.hello.protocol_minor})")
        elif kind == "error":
            print(f"error: {env.error.message}", file=sys.stderr)
            return 1
        elif kind == "camera_info":
            c = env.camera_info
            print(f"camera {c.width_px}x{c.height_px} fx={c.fx_px:.1f} fy={c.fy_px:.1f}")
        elif kind == "marker_observation":
            o = env.marker_observation
            if o.frame_sequence <= last_seq:
                print(f"sequence went backwards: {o.frame_sequence} after {last_seq}", file=sys.stderr)
                return 1
            last_seq = o.frame_sequence
            seen += 1
            if o.status == pb.FOUND:
                t = o.X_CO.translation_m
                print(f"frame {o.frame_sequence} FOUND X_CO t=({t.x:+.3f}, {t.y:+.3f}, {t.z:+.3f}) m "
                      f"rms {o.reprojection_rms_px:.2f} px")
            else:
                print(f"frame {o.frame_sequence} LOST ({o.lost_reason})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
