#!/usr/bin/env bash
# Runs the Python example client against a live vision_server process.
# Usage: python_client_test.sh VISION_SERVER_BIN PYTHON_BINDINGS_DIR
set -euo pipefail
server_bin="$1"; bindings="$2"
here="$(cd "$(dirname "$0")/.." && pwd)"
log="$(mktemp)"
"$server_bin" --source synthetic --port 0 --log-file "$log" 2>/dev/null &
pid=$!
trap 'kill $pid 2>/dev/null || true; rm -f "$log"' EXIT
port=""
for _ in $(seq 1 200); do
  port="$(grep -oE 'listening on [0-9.]+:[0-9]+' "$log" | grep -oE '[0-9]+$' || true)"
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || { echo "vision_server did not start"; exit 1; }
/usr/bin/python3 "$here/scripts/examples/python_client.py" --server "127.0.0.1:$port" --bindings "$bindings" --count 10
