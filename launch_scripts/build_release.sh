#!/usr/bin/env bash
# Builds the release node binary where the scripts need it, with cargo's progress shown:
# a first build compiles about 300 crates (10 to 11 minutes on a 2-core machine), a later
# one takes seconds. Extra arguments go to cargo (e.g. --locked).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "building the release binary (a first build takes about 10 minutes on 2 cores)..." >&2
cargo build --release --bin arm8r "$@" >&2
