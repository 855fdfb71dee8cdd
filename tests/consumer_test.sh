#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, then configures and builds tests/consumer
# against it with find_package(spectral_corr), and runs the result.
set -euo pipefail
BUILD_DIR=$1
SOURCE_DIR=$2
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cmake --install "$BUILD_DIR" --prefix "$WORK/prefix" >/dev/null
cmake -S "$SOURCE_DIR/tests/consumer" -B "$WORK/build" -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$WORK/prefix" >/dev/null
cmake --build "$WORK/build" -j 2 >/dev/null
"$WORK/build/consumer"
