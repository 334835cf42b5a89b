#!/bin/sh
# Regenerates the pictures in docs/images/ from the server's own plots
# (GET /api/v1/simulations/{id}/plot.svg) of the examples' runs:
#   docs/images/paper_hexagon.svg              example 1, (a) constant scale
#   docs/images/paper_hexagon_scaled.svg       example 1, (b) s(t) = 2 + 0.8 sin t
#   docs/images/swap_through_centre.svg        example 2, with avoidance
#   docs/images/swap_through_centre_without.svg  example 2, without
#   docs/images/transient_jacobi12.svg         compare_transients.py
#   (GET /api/v1/stabilizers/{id}/transient.svg)
#
# Usage: examples/make_pictures.sh [PATH/TO/formation-server]
#   (default build/dev/server/formation-server, else build/release/...).
# Starts its own server on a free port with a temporary data directory and
# stops it again; exits non-zero if an example's verdict fails.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
repo=$(dirname "$here")
binary=${1:-}
if [ -z "$binary" ]; then
  for candidate in "$repo/build/dev/server/formation-server" "$repo/build/release/server/formation-server"; do
    if [ -x "$candidate" ]; then binary=$candidate; break; fi
  done
fi
[ -n "$binary" ] && [ -x "$binary" ] || { echo "no formation-server binary (give its path)" >&2; exit 2; }

data=$(mktemp -d "${TMPDIR:-/tmp}/formation-pictures-XXXXXX")
out="$data/stdout"
"$binary" --port 0 --data-dir "$data" >"$out" 2>"$data/log" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$data"' EXIT INT TERM
line=
for _ in $(seq 100); do
  line=$(head -n 1 "$out" 2>/dev/null || true)
  [ -n "$line" ] && break
  sleep 0.1
done
case "$line" in
  "listening on http://"*) url=${line#listening on } ;;
  *) echo "server did not start: $line" >&2; cat "$data/log" >&2; exit 1 ;;
esac

mkdir -p "$repo/docs/images"
/usr/bin/python3 "$here/paper_hexagon.py" --server "$url" --svg "$repo/docs/images/paper_hexagon.svg"
/usr/bin/python3 "$here/swap_through_centre.py" --server "$url" --svg "$repo/docs/images/swap_through_centre.svg"
/usr/bin/python3 "$here/compare_transients.py" --server "$url" --svg "$repo/docs/images/transient_jacobi12.svg"
for f in paper_hexagon paper_hexagon_scaled swap_through_centre swap_through_centre_without transient_jacobi12; do
  grep -q "<svg" "$repo/docs/images/$f.svg" || { echo "docs/images/$f.svg is not SVG" >&2; exit 1; }
done
echo "pictures written to $repo/docs/images/"
