#!/usr/bin/env bash
# Opens a Rerun recording in the real Rerun web viewer, headless, and saves a screenshot.
#
#   scripts/screenshot_recording.sh RECORDING.rrd OUT.png [WAIT_MS]
#
# Needs (installs nothing itself):
#   - the `rerun` CLI of the same version as the recording's SDK: `pip install rerun-sdk==0.36.3`
#   - Debian's Chromium: `apt-get install -y chromium`
#   - Node.js >= 20 (for scripts/cdp_screenshot.mjs, a DevTools client that takes the shot)
# The native viewer under Xvfb starts on llvmpipe but shows a black window here, while the web
# viewer renders with SwiftShader (see ../shared/DESIGN.md, "Recording"). WAIT_MS is how long
# the viewer gets to load and draw before the shot, in real time [default: 30000].
set -euo pipefail

if [[ $# -lt 2 ]]; then
    echo "usage: $0 RECORDING.rrd OUT.png [WAIT_MS]" >&2
    exit 2
fi
rrd=$1
png=$2
wait_ms=${3:-30000}
web_port=${WEB_PORT:-9090}
grpc_port=${GRPC_PORT:-9877}
devtools_port=${DEVTOOLS_PORT:-9222}

for tool in rerun chromium node; do
    command -v "$tool" > /dev/null || {
        echo "error: $tool not found (see the header of $0 for what to install)" >&2
        exit 1
    }
done
[[ -f $rrd ]] || { echo "error: no recording at $rrd" >&2; exit 1; }

# A server left on these ports would serve another recording: refuse to start.
if curl -s "http://127.0.0.1:$web_port/" > /dev/null 2>&1; then
    echo "error: port $web_port is taken (another viewer server?); set WEB_PORT" >&2
    exit 1
fi

log=$(mktemp)
profile=$(mktemp -d)
# In its own process group: `rerun` may be a wrapper (pip's entry point) whose child serves.
setsid rerun --serve-web --web-viewer-port "$web_port" --port "$grpc_port" "$rrd" > "$log" 2>&1 &
server=$!
browser=
cleanup() {
    [[ -n $browser ]] && kill "$browser" 2> /dev/null && wait "$browser" 2> /dev/null
    kill -- "-$server" 2> /dev/null || true
    wait "$server" 2> /dev/null || true
    rm -rf "$profile" "$log"
}
trap cleanup EXIT

# Wait until the web viewer answers (at most 30 s).
for _ in $(seq 60); do
    if curl -sf "http://127.0.0.1:$web_port/" > /dev/null 2>&1; then break; fi
    if ! kill -0 "$server" 2> /dev/null; then
        echo "error: the rerun server stopped:" >&2
        cat "$log" >&2
        exit 1
    fi
    sleep 0.5
done

# The gRPC side loads the recording after the web side answers: give it a moment.
sleep "${SERVER_SETTLE_S:-2}"
url="http://127.0.0.1:$web_port/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A$grpc_port%2Fproxy"
# Chromium's own --screenshot waits in virtual time, which the viewer's background loading
# does not advance (the shot often shows "Loading..."); a DevTools client waits in real time.
chromium --headless=new --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
    --disable-quic --no-first-run --disable-background-networking --disable-component-update \
    --disable-sync --user-data-dir="$profile" --window-size=1600,1000 \
    --remote-debugging-port="$devtools_port" "$url" > /dev/null 2>&1 &
browser=$!
node --experimental-websocket --no-warnings "$(dirname "$0")/cdp_screenshot.mjs" \
    "$devtools_port" "$png" "$wait_ms"
[[ -s $png ]] || { echo "error: no screenshot written to $png" >&2; exit 1; }
echo "screenshot of $rrd written to $png"
