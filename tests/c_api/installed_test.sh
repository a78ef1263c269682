#!/bin/sh
# Installs libmocast_decoder from the build tree into a fresh prefix, builds
# the C test against it with pkg-config alone, runs it, and checks what the
# library exports (only mocast_* symbols) and its soname.
# Usage: installed_test.sh BUILD_DIR C_TEST_SOURCE DATA_DIR CC WORK_DIR
set -eu
build=$1 source=$2 data=$3 cc=$4 work=$5
rm -rf "$work"
mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" --component mocast_decoder
pc=$(find "$prefix" -name mocast_decoder.pc)
[ -n "$pc" ] || { echo "no mocast_decoder.pc installed"; exit 1; }
export PKG_CONFIG_PATH=$(dirname "$pc")
unset PKG_CONFIG_LIBDIR || true
libdir=$(pkg-config --variable=libdir mocast_decoder)
echo "pkg-config: $(pkg-config --cflags --libs mocast_decoder)"
[ -f "$(pkg-config --variable=includedir mocast_decoder)/mocast/c_api.h" ] ||
  { echo "header not installed"; exit 1; }
# shellcheck disable=SC2046
"$cc" -std=c99 -Wall -Wextra -Wpedantic -Werror -o "$work/c_api_test" \
  "$source" $(pkg-config --cflags --libs mocast_decoder) -lm \
  -Wl,-rpath,"$libdir"
# The test binary loads the installed library, not the build tree's.
ldd "$work/c_api_test" | grep "libmocast_decoder" | grep -q "$libdir" ||
  { echo "not linked against $libdir:"; ldd "$work/c_api_test"; exit 1; }
soname=$(objdump -p "$libdir/libmocast_decoder.so" | awk '/SONAME/ {print $2}')
echo "soname: $soname"
case $soname in
  libmocast_decoder.so.[0-9]*) ;;
  *) echo "bad soname '$soname'"; exit 1 ;;
esac
[ -e "$libdir/$soname" ] || { echo "$soname not installed"; exit 1; }
exported=$(nm -D --defined-only "$libdir/libmocast_decoder.so" |
  awk '$2 ~ /^[TDBRVW]$/ {print $3}' | sed 's/@.*//')
others=$(printf '%s\n' "$exported" | grep -v '^mocast_' |
  grep -v '^MOCAST_DECODER_1$' || true)
[ -z "$others" ] || { echo "exports other than mocast_*:"; echo "$others"; exit 1; }
printf '%s\n' "$exported" | grep -q '^mocast_decoder_decode$' ||
  { echo "mocast_decoder_decode not exported"; exit 1; }
echo "exports: $(printf '%s\n' "$exported" | grep -c '^mocast_') mocast_* symbols, nothing else"
"$work/c_api_test" "$data"
