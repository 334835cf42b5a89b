#!/usr/bin/env bash
# Install the Debian packages the build, the tests and the benchmarks need;
# with --server, only what building and running the server needs
# (scripts/run.sh). Skips apt entirely when everything is already
# installed, so repeated runs are fast. Works as root (CI); as another user
# it uses sudo when available.
set -euo pipefail

server_packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev
  libcli11-dev
  # The server's stack: Boost.Beast, JSON, logging, storage (SQLite, and
  # PostgreSQL's client library for --database).
  libboost-dev nlohmann-json3-dev libspdlog-dev libsqlite3-dev libpq-dev
)
test_packages=(
  libgtest-dev libgmock-dev googletest
  libbenchmark-dev
  # Integration tests (Python's standard library) and the README's session.
  python3 curl
  # WebSocket tests
  python3-websockets
  # The store's tests on PostgreSQL: a throw-away cluster of Debian's server
  # (deploy/postgres_cluster.sh), and psql.
  postgresql postgresql-client
  # The reference deployment's test (deploy/): nginx in front of replicas.
  nginx-light
  # The sanitizer tree and the fuzzers: Debian's clang 14 with its ASan,
  # UBSan and libFuzzer runtimes, and llvm-symbolizer for their stacks.
  clang-14 libclang-rt-14-dev llvm-14
  # The format check (scripts/check-format.sh) and the static analysis
  # (scripts/check-tidy.sh, with run-clang-tidy-14).
  clang-format-14 clang-tidy-14
  # The browser viewer's test: Debian's Chromium, driven headless
  # by playwright-core from npm.
  chromium
)
packages=("${server_packages[@]}")
if [[ "${1:-}" != "--server" ]]; then
  packages+=("${test_packages[@]}")
  # The npm test tools (tests/integration/package.json): Debian's Node and
  # npm, unless a Node is installed already (e.g. NodeSource's, which brings
  # its own npm).
  if ! command -v node >/dev/null 2>&1; then
    packages+=(nodejs npm)
  elif ! command -v npm >/dev/null 2>&1; then
    packages+=(npm)
  fi
fi

missing=()
for pkg in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  if [[ "$status" != "install ok installed" ]]; then
    missing+=("$pkg")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages already installed, skipping apt"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
as_root=()
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then
    as_root=(sudo)
  else
    echo "install-deps: not root and sudo is unavailable; install: ${missing[*]}" >&2
    exit 1
  fi
fi

export DEBIAN_FRONTEND=noninteractive
"${as_root[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update
"${as_root[@]}" env DEBIAN_FRONTEND=noninteractive \
  apt-get install -y --no-install-recommends "${packages[@]}"
echo "install-deps: done"
