#!/usr/bin/env bash
# TLS and tokens end to end through the command lines: certificates from
# scripts/make-certs; a vision_server that requires TLS client certificates and
# tokens bound to roles; inspect and control_client with the right flags get the
# stream; without a certificate, without TLS, with a wrong token or with another
# role's token they get nothing and exit with an error that says so.
# Usage: tls_processes_test.sh BUILD_DIR
set -euo pipefail
build="$1"
here="$(cd "$(dirname "$0")/../.." && pwd)"
tmp="$(mktemp -d)"
pid=""
trap '[ -n "$pid" ] && kill $pid 2>/dev/null; rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$here/scripts/make-certs" "$tmp/pki" > /dev/null
head -c 32 /dev/urandom | base64 > "$tmp/token" && chmod 600 "$tmp/token"
head -c 32 /dev/urandom | base64 > "$tmp/cc.token" && chmod 600 "$tmp/cc.token"
head -c 32 /dev/urandom | base64 > "$tmp/wrong.token" && chmod 600 "$tmp/wrong.token"
pki="$tmp/pki"

# A bad file is named in the error and the server does not start.
if "$build/vision_server/vision_server" --source synthetic --port 0 --tls-cert "$tmp/nope.pem" --tls-key "$pki/server.key" \
     > "$tmp/bad.out" 2>&1; then fail "vision_server started with a missing certificate"; fi
grep -q -- "--tls-cert '$tmp/nope.pem': no such file" "$tmp/bad.out" || { cat "$tmp/bad.out"; fail "error does not name the file"; }

"$build/vision_server/vision_server" --source synthetic --port 0 --log-file "$tmp/server.log" \
  --tls-cert "$pki/server.pem" --tls-key "$pki/server.key" --tls-client-ca "$pki/ca.pem" --tls-require-client-cert \
  --auth-token-file "inspector=$tmp/token" --auth-token-file "control_client=$tmp/cc.token" > /dev/null 2>&1 &
pid=$!
port=""
for _ in $(seq 1 200); do
  port="$(grep -oE 'listening on [0-9.]+:[0-9]+' "$tmp/server.log" 2>/dev/null | grep -oE '[0-9]+$' || true)"
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || fail "vision_server did not start"
server="127.0.0.1:$port"
client_tls=(--tls-ca "$pki/ca.pem" --tls-cert "$pki/client.pem" --tls-key "$pki/client.key")

# With certificate and token: the stream.
timeout 20 "$build/inspect/inspect" --server "$server" "${client_tls[@]}" --auth-token-file "$tmp/token" \
  echo --type marker_observation --count 5 > "$tmp/echo.out" 2> "$tmp/echo.err" || { cat "$tmp/echo.err"; fail "inspect echo over TLS"; }
[ "$(grep -c '"marker_observation"' "$tmp/echo.out")" = 5 ] || { cat "$tmp/echo.out"; fail "expected 5 observations"; }

# No client certificate: refused, exit status 4, nothing printed.
rc=0
timeout 20 "$build/inspect/inspect" --server "$server" --tls-ca "$pki/ca.pem" --auth-token-file "$tmp/token" \
  echo --count 1 > "$tmp/nocert.out" 2> "$tmp/nocert.err" || rc=$?
[ "$rc" = 4 ] || { cat "$tmp/nocert.err"; fail "inspect without a client certificate exited $rc, expected 4"; }
[ ! -s "$tmp/nocert.out" ] || fail "inspect without a client certificate printed data"

# Plain TCP to the TLS server: refused the same way.
rc=0
timeout 20 "$build/inspect/inspect" --server "$server" --auth-token-file "$tmp/token" echo --count 1 \
  > "$tmp/plain.out" 2> "$tmp/plain.err" || rc=$?
[ "$rc" = 4 ] || { cat "$tmp/plain.err"; fail "plain inspect exited $rc, expected 4"; }
[ ! -s "$tmp/plain.out" ] || fail "plain inspect printed data"

# A wrong token: refused, exit status 4, the reason on stderr, at once (no retries).
rc=0
timeout 20 "$build/inspect/inspect" --server "$server" "${client_tls[@]}" --auth-token-file "$tmp/wrong.token" \
  echo --count 1 > "$tmp/wrong.out" 2> "$tmp/wrong.err" || rc=$?
[ "$rc" = 4 ] || { cat "$tmp/wrong.err"; fail "inspect with a wrong token exited $rc, expected 4"; }
grep -q "refused by the server: UNAUTHENTICATED: authentication failed: wrong auth_token" "$tmp/wrong.err" \
  || { cat "$tmp/wrong.err"; fail "the refusal is not named"; }
[ ! -s "$tmp/wrong.out" ] || fail "inspect with a wrong token printed data"

# The control client's token does not make inspect a control client's peer... nor the
# inspector's token a control client: the role is proved by its token.
rc=0
timeout 20 "$build/control_client/control_client" --server "$server" "${client_tls[@]}" --auth-token-file "$tmp/token" \
  --duration 3 --quiet-observations > "$tmp/role.out" 2>&1 || rc=$?
grep -q "refused by the server: UNAUTHENTICATED: authentication failed: this auth_token is for role inspector" "$tmp/role.out" \
  || { cat "$tmp/role.out"; fail "control_client with the inspector's token was not refused, loudly"; }
grep -q "WAITING -> FOUND" "$tmp/role.out" && fail "control_client with the inspector's token got observations"

# The control client finds the marker over TLS.
timeout 30 "$build/control_client/control_client" --server "$server" "${client_tls[@]}" --auth-token-file "$tmp/cc.token" \
  --duration 3 --quiet-observations > "$tmp/client.out" 2>&1 || { cat "$tmp/client.out"; fail "control_client over TLS"; }
grep -q "WAITING -> FOUND" "$tmp/client.out" || { cat "$tmp/client.out"; fail "control_client never found the marker"; }

grep -q "TLS handshake failed" "$tmp/server.log" || fail "the server did not log the refused handshakes"
grep -q "peer certificate CN=vgrasp-client\|connected: .*TLSv1" "$tmp/server.log" || fail "no TLS client in the server log"
echo "refused without a certificate: $(tail -1 "$tmp/nocert.err")"
echo "refused without TLS: $(tail -1 "$tmp/plain.err")"
echo "refused with a wrong token: $(tail -1 "$tmp/wrong.err")"
echo "tls_processes_test: ok (port $port)"
