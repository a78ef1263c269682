#!/usr/bin/env bash
# The container image, built and started: scripts/image (podman build
# --isolation chroot; the Debian 12 base made with debootstrap where none is
# there), then the image's root file system (podman image mount) checked:
# mocastd and mocast in /usr/local/bin with every shared library found, the
# non-root user of USER, no compiler left, HEALTHCHECK / ENTRYPOINT / labels
# in the image's config; the entrypoint started from that root (chroot, as
# USER) answers grpc.health.v1 through the image's own `mocast health` and
# serves /metrics. Where `podman run` works, the image also runs with it.
#
# SLOW (debootstrap, then a full compile in the build stage): it runs only
# with MOCAST_IMAGE_TEST=1 and otherwise exits 77 (skipped) saying so.
# Prints the build time and the image's size. Env: MOCAST_IMAGE_TAG
# (default localhost/mocast:test); MOCAST_IMAGE_REUSE=1 checks an image of
# that tag already built by scripts/image instead of building it.
set -euo pipefail
root_dir=$(cd "$(dirname "$0")/../.." && pwd)
if [ "${MOCAST_IMAGE_TEST:-0}" != 1 ]; then
  echo "SKIP: the image test builds the image (debootstrap and a full compile: tens of"
  echo "minutes on 2 cores, past CI's budget); run it with MOCAST_IMAGE_TEST=1"
  exit 77
fi
if ! command -v podman >/dev/null; then
  echo "SKIP: podman is not installed (scripts/setup installs it)"
  exit 77
fi
[ "$(id -u)" -eq 0 ] || { echo "SKIP: needs root (debootstrap, podman image mount, chroot)"; exit 77; }

tag=${MOCAST_IMAGE_TAG:-localhost/mocast:test}
work=$(mktemp -d)
mnt=
pid=
failed=0
cleanup() {
  [ -n "$pid" ] && kill -TERM "$pid" 2>/dev/null && wait "$pid" 2>/dev/null
  [ -n "$mnt" ] && podman image unmount "$tag" >/dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; failed=1; }
ok() { echo "ok: $*"; }

if [ "${MOCAST_IMAGE_REUSE:-0}" = 1 ] && podman image exists "$tag"; then
  echo "image: checking $tag as built (MOCAST_IMAGE_REUSE=1)"
else
  start=$(date +%s)
  "$root_dir/scripts/image" "$tag" >"$work/build.log" 2>&1 ||
    { tail -n 40 "$work/build.log"; echo "FAIL: scripts/image"; exit 1; }
  build_s=$(($(date +%s) - start))
  grep -E '^(image:|base made)' "$work/build.log" || true
  echo "image: build took $build_s s"
fi

# The image's config.
config() { podman image inspect --format "$1" "$tag"; }
[ "$(config '{{.Config.User}}')" = 10001:10001 ] && ok "USER 10001:10001" || fail "USER is $(config '{{.Config.User}}')"
[ "$(config '{{json .Config.Entrypoint}}')" = '["/usr/local/bin/mocastd"]' ] &&
  ok "ENTRYPOINT mocastd" || fail "ENTRYPOINT is $(config '{{json .Config.Entrypoint}}')"
health=$(podman image inspect --format '{{json .Config.Healthcheck}}' "$tag" 2>/dev/null || true)
grep -q 'mocast' <<<"$health" && ok "HEALTHCHECK $health" || fail "no HEALTHCHECK in the image ($health)"
labels=$(config '{{json .Labels}}')
for l in title version revision description; do
  grep -q "org.opencontainers.image.$l" <<<"$labels" && ok "label $l" || fail "no label org.opencontainers.image.$l"
done
exposed=$(config '{{json .Config.ExposedPorts}}')
grep -q 50051 <<<"$exposed" && grep -q 9464 <<<"$exposed" && ok "EXPOSE $exposed" || fail "EXPOSE is $exposed"

# Its root file system.
mnt=$(podman image mount "$tag")
for b in mocastd mocast; do
  [ -x "$mnt/usr/local/bin/$b" ] && ok "/usr/local/bin/$b" || fail "no /usr/local/bin/$b"
done
missing=$(chroot "$mnt" /usr/bin/ldd /usr/local/bin/mocastd /usr/local/bin/mocast | grep 'not found' || true)
[ -z "$missing" ] && ok "every shared library is in the image" || fail "missing libraries: $missing"
grep -q '^mocast:x:10001:10001:' "$mnt/etc/passwd" && ok "user mocast is uid 10001" || fail "no user mocast 10001 in /etc/passwd"
for tool in /usr/bin/g++ /usr/bin/c++ /usr/bin/cmake /usr/bin/protoc /usr/include/grpcpp; do
  [ ! -e "$mnt$tool" ] && ok "no $tool" || fail "$tool is in the runtime image"
done
du_mb=$(du -sm "$mnt" | cut -f1)
size=$(config '{{.Size}}')
echo "image: $tag is $((size / 1000000)) MB ($size bytes; root file system $du_mb MiB)"

# The entrypoint, started from the image's root as its user, on loopback
# ports the OS picks (chroot shares this machine's network).
timeout -k 5 120 chroot --userspec=10001:10001 "$mnt" /usr/local/bin/mocastd \
  --listen 127.0.0.1:0 --metrics-listen 127.0.0.1:0 >"$work/mocastd.log" 2>&1 &
pid=$!
address=
for _ in $(seq 300); do
  address=$(grep -oE 'listening on [^ ]+' "$work/mocastd.log" | awk '{print $3}') && [ -n "$address" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
metrics=$(grep -oE 'http://[^ ]+/metrics' "$work/mocastd.log" || true)
if [ -z "$address" ]; then
  fail "the image's mocastd did not start: $(cat "$work/mocastd.log")"
else
  ok "the image's mocastd runs as uid $(ps -o uid= -p "$(pgrep -P "$pid" | head -n 1)" 2>/dev/null | tr -d ' ') on $address"
  answer=$(chroot --userspec=10001:10001 "$mnt" /usr/local/bin/mocast health --server "$address" 2>&1) || true
  [ "$answer" = SERVING ] && ok "grpc.health.v1 (the image's mocast health): SERVING" || fail "mocast health: $answer"
  scrape=$(curl -fsS --max-time 10 "$metrics" || true)
  grep -q '^mocast_streams ' <<<"$scrape" && ok "/metrics serves mocast_streams" || fail "no mocast_streams at $metrics"
  kill -TERM "$pid"
  wait "$pid" && ok "stops cleanly on SIGTERM" || fail "exit status $? on SIGTERM"
  pid=
fi
podman image unmount "$tag" >/dev/null
mnt=

# podman run, where this machine's OCI runtime can start containers.
if timeout 120 podman run --rm --network none --entrypoint /usr/local/bin/mocast "$tag" --help >"$work/run.log" 2>&1; then
  ok "podman run works: $(head -n 1 "$work/run.log")"
else
  echo "NOTE: podman run does not work here ($(tail -n 1 "$work/run.log")); checked from the root file system instead"
fi

[ "$failed" -eq 0 ] && echo "image test: passed" || { echo "image test: FAILED"; exit 1; }
