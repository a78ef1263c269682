#!/usr/bin/env bash
# deploy/systemd/mocastd.service: `systemd-analyze verify` prints nothing
# (no unknown key, no bad value; ExecStart pointed at the built mocastd so
# that the binary check applies), the hardening options are set, and the
# flags of ExecStart are ones mocastd accepts (it starts with them).
# Usage: systemd_test.sh MOCASTD. Exit 77 (skipped) without systemd-analyze.
set -euo pipefail
mocastd=$(readlink -f "$1")
unit=$(dirname "$0")/../../deploy/systemd/mocastd.service
if ! command -v systemd-analyze >/dev/null; then
  echo "SKIP: systemd-analyze is not installed"
  exit 77
fi
[ -x "$mocastd" ] || { echo "FAIL: $mocastd is missing: build the mocastd target"; exit 1; }
work=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
sed "s|/usr/local/bin/mocastd|$mocastd|" "$unit" >"$work/mocastd.service"
status=0
output=$(systemd-analyze verify "$work/mocastd.service" 2>&1) || status=$?
if [ "$status" -ne 0 ] || [ -n "$output" ]; then
  echo "FAIL: systemd-analyze verify (exit $status):"
  echo "$output"
  exit 1
fi
echo "ok: systemd-analyze verify is clean"

failed=0
for option in DynamicUser=yes ProtectSystem=strict NoNewPrivileges=yes \
  ProtectHome=yes PrivateTmp=yes PrivateDevices=yes CapabilityBoundingSet= \
  RestrictAddressFamilies= SystemCallFilter=@system-service MemoryDenyWriteExecute=yes; do
  if ! grep -q "^$option" "$unit"; then
    echo "FAIL: $option is not set"
    failed=1
  fi
done
[ "$failed" -eq 0 ] && echo "ok: hardening options set"

# ExecStart's flags, with loopback ports the OS picks, start mocastd.
exec_start=$(sed -n 's/^ExecStart=//p' "$unit")
read -r -a argv <<<"$exec_start"
flags=()
for arg in "${argv[@]:1}"; do
  case "$arg" in
    '$MOCASTD_ARGS') ;;
    --listen=*) flags+=(--listen=127.0.0.1:0) ;;
    --metrics-listen=*) flags+=(--metrics-listen=127.0.0.1:0) ;;
    *) flags+=("$arg") ;;
  esac
done
timeout -k 5 60 "$mocastd" "${flags[@]}" >"$work/out" 2>&1 &
pid=$!
for _ in $(seq 300); do
  grep -q 'listening on' "$work/out" && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
if grep -q 'listening on' "$work/out"; then
  echo "ok: mocastd starts with ExecStart's flags (${flags[*]})"
else
  echo "FAIL: mocastd did not start with ExecStart's flags: $(cat "$work/out")"
  failed=1
fi
kill -TERM "$pid"
wait "$pid" || { echo "FAIL: mocastd did not stop cleanly on SIGTERM"; failed=1; }
pid=
[ "$failed" -eq 0 ] && echo "systemd: unit verified" || exit 1
