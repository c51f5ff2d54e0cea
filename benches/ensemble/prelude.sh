# Sourced by the ensemble benches: from the repository root, the release pinstudy and a
# scratch folder removed on exit.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
PIN=target/release/pinstudy
[ -x "$PIN" ] || { echo "build first: cargo build --release -p studies" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
