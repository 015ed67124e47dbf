#!/usr/bin/env bash
# Container smoke test for uavplan: builds the real image, runs it, exercises it, and
# removes everything it made. Self-contained for a fresh Debian machine run as root:
# installs docker.io / debootstrap / curl if missing, starts a private dockerd (own
# socket, data and exec roots, overlay2 or else vfs storage, no iptables, no bridge) and
# stops it again.
#
#   bash docker/smoke.sh
#
# Environment (all optional):
#   UAVPLAN_WHEEL_DIR     directory holding a prebuilt uavplan-*.whl (newest is used);
#                         unset: the wheel is built here with `pip wheel --no-deps .`
#   UAVPLAN_DEBIAN_MIRROR Debian mirror for debootstrap (default: the one apt uses)
#   UAVPLAN_SMOKE_PORT    host port for the container (default: a free one)
#   UAVPLAN_SMOKE_WORKDIR parent for the scratch directory (default: /tmp)
#   UAVPLAN_SMOKE_KEEP=1  keep the scratch directory (logs) after the run
#   UAVPLAN_SMOKE_STORAGE_DRIVER  auto (default: overlay2, falling back to vfs), overlay2, vfs
#   UAVPLAN_SMOKE_TIMEOUT overall time budget in seconds (default 1500); each step's own
#                         timeout is cut to what is left of it
#
# The image is built through the Dockerfile's prebuilt-wheel path on a debootstrapped
# bookworm base, because no container registry is reachable here and Debian's cargo is
# too old for pyo3 (see docker/README.md). Prints `smoke: N passed, M failed` last and
# exits non-zero on any failure. Every wait has a timeout.

set -uo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DOCKERFILE="$REPO/docker/Dockerfile"
CA_BUNDLE=/etc/ssl/certs/ca-certificates.crt
SUITE=bookworm
TAG="uavplan-smoke-$$"
IMAGE="localhost/uavplan:$TAG"
BASE_IMAGE="localhost/debian-base:$SUITE"
CONTAINER="$TAG"
PLAN_BODY='{"state":{"position":[0,0],"velocity":[10,0],"time":0},"goal":[100,100],"static_obstacles":[{"center":[50,50],"radius":5}],"objective":"length"}'
BAD_BODY='{"state":{"position":[0,0],"velocity":[10,0],"time":0},"goal":[100,100],"static_obstacles":[{"center":[50,50],"radius":-1}],"objective":"length"}'

PASSED=0
FAILED=0
WORK=""
DOCKERD_PID=""
T_START=$(date +%s)
DEADLINE=$((T_START + ${UAVPLAN_SMOKE_TIMEOUT:-1500}))

log() { printf 'smoke: [%3ds] %s\n' "$(( $(date +%s) - T_START ))" "$*"; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }
pass() { PASSED=$((PASSED + 1)); log "PASS $*"; }
fail() { FAILED=$((FAILED + 1)); log "FAIL $*"; }
# A failure that leaves nothing further to check: count it and stop (the trap cleans up).
fatal() { fail "$*"; exit 1; }
show_tail() { [ -f "$1" ] && { echo "----- last lines of $1"; tail -n "${2:-40}" "$1"; echo "-----"; }; }

# budget N: N seconds, or what is left of the overall budget if that is less (min 1).
budget() {
    local left=$((DEADLINE - $(date +%s)))
    [ "$left" -lt 1 ] && left=1
    [ "$1" -lt "$left" ] && echo "$1" || echo "$left"
}
D() { timeout "$(budget "${DT:-120}")" /usr/bin/docker "$@"; }
# run N CMD...: a long step, in the background so a TERM/INT to this script is handled at
# once (the trap then stops the step); at most N seconds (and within the overall budget).
CHILD=""
run() {
    local t=$1 rc
    shift
    timeout "$(budget "$t")" "$@" &
    CHILD=$!
    wait "$CHILD"
    rc=$?
    CHILD=""
    return "$rc"
}

# Private dockerd (step 2) and its shutdown (also used by the EXIT trap). Own socket, data
# root and exec root under $WORK; no iptables, no bridge (containers and builds use the host
# network). Storage: overlay2 where this kernel and file system allow it (fast), else vfs
# (always works, copies every layer); auto tries them in that order.
start_dockerd() {
    rm -rf "$WORK/data" "$WORK/exec"
    mkdir -p "$WORK/data" "$WORK/exec"
    echo "=== dockerd --storage-driver $1" >>"$WORK/dockerd.log"
    setsid dockerd --data-root "$WORK/data" --exec-root "$WORK/exec" -H "$DOCKER_HOST" \
        --pidfile "$WORK/dockerd.pid" --storage-driver "$1" --iptables=false --ip-masq=false \
        --bridge=none >>"$WORK/dockerd.log" 2>&1 </dev/null &
    DOCKERD_PID=$!
    local limit=$(( $(date +%s) + 60 ))
    while [ "$(date +%s)" -lt "$limit" ]; do
        kill -0 "$DOCKERD_PID" 2>/dev/null || return 1
        if DT=5 D version >/dev/null 2>&1; then
            [ -s "$WORK/dockerd.pid" ] && DOCKERD_PID=$(cat "$WORK/dockerd.pid")
            STORAGE=$1
            return 0
        fi
        sleep 0.5
    done
    return 1
}
stop_dockerd() {
    if [ -n "$DOCKERD_PID" ] && kill -0 "$DOCKERD_PID" 2>/dev/null; then
        kill -TERM "$DOCKERD_PID" 2>/dev/null
        for _ in $(seq 1 100); do kill -0 "$DOCKERD_PID" 2>/dev/null || break; sleep 0.2; done
        if kill -0 "$DOCKERD_PID" 2>/dev/null; then
            log "dockerd did not stop in 20 s, killing it"
            kill -KILL "$DOCKERD_PID" 2>/dev/null
        fi
    fi
    # dockerd's own containerd lives in its own process group; make sure it is gone.
    local cpid
    cpid=$(cat "$WORK/exec/containerd/containerd.pid" 2>/dev/null)
    if [ -n "$cpid" ] && kill -0 "$cpid" 2>/dev/null; then
        kill -TERM "$cpid" 2>/dev/null
        for _ in $(seq 1 50); do kill -0 "$cpid" 2>/dev/null || break; sleep 0.2; done
        kill -KILL "$cpid" 2>/dev/null
    fi
    DOCKERD_PID=""
    # dockerd leaves a netns bind mount (and overlay mounts if killed) under its roots, and
    # an interrupted debootstrap its proc/sys mounts.
    awk -v w="$WORK/" 'index($2, w) == 1 { print $2 }' /proc/mounts | sort -r |
        while read -r m; do umount -l "$m" 2>/dev/null; done
}
# The script's own stdout/stderr, for the traps: a signal can arrive while a step's
# output is redirected to its log file.
exec 3>&1 4>&2
cleanup() {
    local rc=$?
    exec 1>&3 2>&4
    trap - EXIT INT TERM
    DEADLINE=$(( $(date +%s) + 120 ))
    if [ -n "$CHILD" ] && kill -0 "$CHILD" 2>/dev/null; then
        kill -TERM "$CHILD" 2>/dev/null
        for _ in $(seq 1 50); do kill -0 "$CHILD" 2>/dev/null || break; sleep 0.2; done
        kill -KILL "$CHILD" 2>/dev/null
    fi
    if [ -n "$DOCKERD_PID" ] && kill -0 "$DOCKERD_PID" 2>/dev/null; then
        # Images and build cache go with the data root below.
        DT=30 D rm -f "$CONTAINER" >/dev/null 2>&1
        log "stopping dockerd"
    fi
    [ -n "$WORK" ] && stop_dockerd
    if [ -n "$WORK" ] && [ -d "$WORK" ]; then
        if [ "${UAVPLAN_SMOKE_KEEP:-0}" = 1 ]; then
            log "kept $WORK"
        else
            log "removing $WORK"
            rm -rf "$WORK"
        fi
    fi
    [ "$rc" -ne 0 ] && [ "$FAILED" -eq 0 ] && FAILED=1
    log "total time $(( $(date +%s) - T_START )) s"
    echo "smoke: $PASSED passed, $FAILED failed"
    [ "$FAILED" -eq 0 ] && exit 0
    exit 1
}
trap cleanup EXIT
trap 'log "interrupted" >&3; exit 130' INT TERM

# --- 0. prerequisites ------------------------------------------------------------------
[ "$(id -u)" = 0 ] || fatal "must run as root (it starts its own dockerd)"
need=()
[ -x /usr/bin/docker ] && command -v dockerd >/dev/null 2>&1 || need+=(docker.io)
command -v debootstrap >/dev/null 2>&1 || need+=(debootstrap)
command -v curl >/dev/null 2>&1 || need+=(curl)
if [ "${#need[@]}" -gt 0 ]; then
    log "installing ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    run 300 apt-get update -qq >/dev/null || fatal "apt-get update"
    run 600 apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null ||
        fatal "apt-get install ${need[*]}"
fi
command -v python3 >/dev/null 2>&1 || fatal "python3 not found"

mkdir -p "${UAVPLAN_SMOKE_WORKDIR:-/tmp}"
WORK="$(mktemp -d "${UAVPLAN_SMOKE_WORKDIR:-/tmp}/uavplan-smoke.XXXXXX")" || fatal "mktemp"
mkdir -p "$WORK/data" "$WORK/exec" "$WORK/ctx"
export DOCKER_HOST="unix://$WORK/docker.sock"
export DOCKER_BUILDKIT=1
unset DOCKER_CONTEXT DOCKER_CONFIG
export DOCKER_CONFIG="$WORK/client"

# --- 1. wheel (first: the likeliest failure, and it needs no docker) ---------------
t0=$(now)
if [ -n "${UAVPLAN_WHEEL_DIR:-}" ]; then
    wheel=$(ls -t "$UAVPLAN_WHEEL_DIR"/uavplan-*.whl 2>/dev/null | head -n 1)
    [ -n "$wheel" ] || fatal "no uavplan-*.whl in UAVPLAN_WHEEL_DIR=$UAVPLAN_WHEEL_DIR"
    cp "$wheel" "$WORK/ctx/" || fatal "copy wheel"
    pass "prebuilt wheel $(basename "$wheel")"
else
    log "building the wheel on the host (pip wheel --no-deps $REPO)"
    run 1200 python3 -m pip wheel --no-deps --wheel-dir "$WORK/wheels" "$REPO" \
        >"$WORK/wheel.log" 2>&1 || { show_tail "$WORK/wheel.log" 60; fatal "wheel build"; }
    wheel=$(ls -t "$WORK"/wheels/uavplan-*.whl 2>/dev/null | head -n 1)
    [ -n "$wheel" ] || fatal "pip wheel made no uavplan-*.whl"
    cp "$wheel" "$WORK/ctx/"
    pass "wheel $(basename "$wheel") built ($(elapsed "$t0" "$(now)") s)"
fi

# --- 2. private dockerd ------------------------------------------------------------------
STORAGE=""
driver="${UAVPLAN_SMOKE_STORAGE_DRIVER:-auto}"
case "$driver" in
    auto)
        start_dockerd overlay2 || { stop_dockerd; log "overlay2 unavailable, using vfs"; start_dockerd vfs; } ;;
    *) start_dockerd "$driver" ;;
esac
[ -n "$STORAGE" ] || { show_tail "$WORK/dockerd.log"; fatal "dockerd did not start (log above)"; }
log "dockerd $(DT=5 D version --format '{{.Server.Version}}') up (pid $DOCKERD_PID, storage $STORAGE)"

# --- 3. base image: debootstrap bookworm minbase -------------------------------------------
mirror="${UAVPLAN_DEBIAN_MIRROR:-}"
if [ -z "$mirror" ]; then
    mirror=$(python3 - <<'EOF'
import glob, re
uris = []
for path in ["/etc/apt/sources.list"] + sorted(glob.glob("/etc/apt/sources.list.d/*")):
    try:
        text = open(path).read()
    except OSError:
        continue
    if path.endswith(".sources"):
        for stanza in re.split(r"\n\s*\n", text):
            m = re.search(r"^URIs:\s*(.+)$", stanza, re.M)
            if m:
                uris += m.group(1).split()
    else:
        for line in text.splitlines():
            parts = line.split("#", 1)[0].split()
            if parts and parts[0] == "deb":
                parts = [p for p in parts[1:] if not p.startswith("[")]
                if parts:
                    uris.append(parts[0])
for uri in uris:
    if re.search(r"/debian/?$", uri) and "security" not in uri:
        print(uri.rstrip("/"))
        break
EOF
)
fi
mirror="${mirror:-http://deb.debian.org/debian}"
keyring=()
[ -f /usr/share/keyrings/debian-archive-keyring.gpg ] &&
    keyring=(--keyring=/usr/share/keyrings/debian-archive-keyring.gpg)
t0=$(now)
log "debootstrap $SUITE from $mirror"
# python3 and python3-venv go in here, so the image build needs no apt at all (the
# Dockerfile would otherwise apt-get them; both ways work, this one is faster).
run 600 debootstrap --variant=minbase --include=python3,python3-venv "${keyring[@]}" \
    "$SUITE" "$WORK/rootfs" "$mirror" \
    >"$WORK/debootstrap.log" 2>&1 || { show_tail "$WORK/debootstrap.log"; fatal "debootstrap"; }
R="$WORK/rootfs"
# Slim it the way the official -slim images are: no apt lists/caches, docs, man, locales.
rm -rf "$R"/var/lib/apt/lists/* "$R"/var/cache/apt/*.bin "$R"/var/cache/apt/archives/*.deb \
    "$R"/usr/share/man/* "$R"/usr/share/info/* "$R"/var/log/*.log
find "$R/usr/share/doc" -mindepth 1 -type f ! -name copyright -delete 2>/dev/null
find "$R/usr/share/locale" -mindepth 1 -maxdepth 1 ! -name locale.alias -exec rm -rf {} + 2>/dev/null
mkdir -p "$R/etc/dpkg/dpkg.cfg.d"
cat >"$R/etc/dpkg/dpkg.cfg.d/slim" <<'EOF'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
EOF
echo "deb $mirror $SUITE main" >"$R/etc/apt/sources.list"
tar -C "$R" -c -f "$WORK/base.tar" . || fatal "tar of the base rootfs"
rm -rf "$R"
import_and_probe() {
    DT=300 D import "$WORK/base.tar" "$BASE_IMAGE" >/dev/null &&
        DT=60 D run --rm --network=none "$BASE_IMAGE" true >>"$WORK/dockerd.log" 2>&1
}
if ! import_and_probe; then
    if [ "$driver" = auto ] && [ "$STORAGE" = overlay2 ]; then
        log "overlay2 cannot run containers here, restarting dockerd with vfs"
        stop_dockerd
        start_dockerd vfs || { show_tail "$WORK/dockerd.log"; fatal "dockerd (vfs) did not come up"; }
        import_and_probe || { show_tail "$WORK/dockerd.log"; fatal "base image import / first container run"; }
    else
        show_tail "$WORK/dockerd.log"
        fatal "base image import / first container run"
    fi
fi
rm -f "$WORK/base.tar"
pass "base image $BASE_IMAGE ($(elapsed "$t0" "$(now)") s)"

# --- 4. image -----------------------------------------------------------------------------
secret=()
[ -f "$CA_BUNDLE" ] && secret=(--secret "id=ca,src=$CA_BUNDLE")
t0=$(now)
run 1200 /usr/bin/docker build --network=host --progress=plain -f "$DOCKERFILE" \
    --build-arg WHEEL_SOURCE=prebuilt --build-arg PYTHON_IMAGE="$BASE_IMAGE" \
    "${secret[@]}" -t "$IMAGE" "$WORK/ctx" >"$WORK/build.log" 2>&1 ||
    { show_tail "$WORK/build.log" 60; fatal "docker build"; }
BUILD_S=$(elapsed "$t0" "$(now)")
pass "image built in $BUILD_S s"

SIZE_B=$(D image inspect -f '{{.Size}}' "$IMAGE")
SIZE_MB=$(awk -v b="$SIZE_B" 'BEGIN { printf "%.1f", b / 1e6 }')
if [ "$SIZE_B" -lt 390000000 ]; then pass "image size $SIZE_MB MB (< 390 MB)"
else fail "image size $SIZE_MB MB (>= 390 MB)"; fi

IMG_USER=$(D image inspect -f '{{.Config.User}}' "$IMAGE")
case "$IMG_USER" in
    "" | root | 0 | 0:* | root:*) fail "image USER is '$IMG_USER' (root)" ;;
    *) pass "image USER $IMG_USER" ;;
esac
[ -n "$(D image inspect -f '{{if .Config.Healthcheck}}{{.Config.Healthcheck.Test}}{{end}}' "$IMAGE")" ] &&
    pass "image has a HEALTHCHECK" || fail "image has no HEALTHCHECK"

tools=$(D run --rm --network=none --entrypoint sh "$IMAGE" -c \
    'for t in gcc cc c++ g++ clang rustc cargo ld as make maturin pip pip3; do command -v "$t"; done; true' 2>&1)
[ -z "$tools" ] && pass "no compiler, build tool or pip in the image" ||
    fail "build tools found in the image: $(echo $tools)"
if [ -f "$CA_BUNDLE" ]; then
    ca_size=$(stat -c %s "$CA_BUNDLE")
    ca_sum=$(sha256sum "$CA_BUNDLE" | cut -d' ' -f1)
    found=$(D run --rm --network=none --entrypoint sh "$IMAGE" -c \
        "find / -xdev -type f -size ${ca_size}c -exec sha256sum {} + 2>/dev/null" | grep -c "$ca_sum")
    [ "$found" = 0 ] && pass "host CA bundle (build secret) not baked into the image" ||
        fail "host CA bundle found in the image"
fi

# --- 5. run ------------------------------------------------------------------------------
PORT="${UAVPLAN_SMOKE_PORT:-$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')}"
BASE="http://127.0.0.1:$PORT"
t0=$(now)
# Same restrictions as the Kubernetes securityContext: read-only root, no capabilities.
D run -d --name "$CONTAINER" --network=host --read-only --tmpfs /tmp \
    --cap-drop ALL --security-opt no-new-privileges \
    --health-interval 1s --health-start-period 30s \
    -e UAVPLAN_PORT="$PORT" -e UAVPLAN_WORKERS=2 "$IMAGE" >/dev/null ||
    fatal "docker run"
healthy=0
limit=$(( $(date +%s) + 60 ))
while [ "$(date +%s)" -lt "$limit" ]; do
    if [ "$(DT=5 D inspect -f '{{.State.Running}}' "$CONTAINER" 2>/dev/null)" != true ]; then
        D logs "$CONTAINER" 2>&1 | tail -n 40
        fatal "container exited before becoming healthy"
    fi
    if curl -fsS -m 1 -o /dev/null "$BASE/healthz" 2>/dev/null; then healthy=1; break; fi
    sleep 0.1
done
if [ "$healthy" = 1 ]; then
    t1=$(now)
    HEALTHY_S=$(elapsed "$t0" "$t1")
    started=$(DT=5 D inspect -f '{{.State.StartedAt}}' "$CONTAINER")
    PROC_S=$(python3 -c 'import datetime as d, sys
s = sys.argv[1].rstrip("Z").split(".")
t = d.datetime.fromisoformat(s[0]).replace(tzinfo=d.timezone.utc).timestamp() + float("0." + (s[1] if len(s) > 1 else "0"))
print("%.2f" % (float(sys.argv[2]) - t))' "$started" "$t1" 2>/dev/null || echo "?")
    pass "GET /healthz 200 after $HEALTHY_S s from docker run ($PROC_S s after the process started)"
else
    D logs "$CONTAINER" 2>&1 | tail -n 40
    fatal "no healthy answer on /healthz within 60 s"
fi

body=$(curl -sS -m 5 "$BASE/healthz")
python3 -c 'import json, sys; assert json.loads(sys.argv[1]) == {"status": "ok"}, sys.argv[1]' "$body" 2>/dev/null &&
    pass "/healthz body $body" || fail "/healthz body: $body"

ready=0
limit=$(( $(date +%s) + 30 ))
while [ "$(date +%s)" -lt "$limit" ]; do
    code=$(curl -sS -m 2 -o /dev/null -w '%{http_code}' "$BASE/readyz" 2>/dev/null)
    [ "$code" = 200 ] && { ready=1; break; }
    sleep 0.5
done
[ "$ready" = 1 ] && pass "GET /readyz 200" || fail "GET /readyz: last status ${code:-none} after 30 s"

code=$(curl -sS -m 30 -o "$WORK/plan.json" -w '%{http_code}' -H 'content-type: application/json' \
    -X POST --data "$PLAN_BODY" "$BASE/plan")
if [ "$code" = 200 ] && python3 - "$WORK/plan.json" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1]))
assert isinstance(doc.get("segments"), list) and doc["segments"], doc
print(f"smoke: plan has {len(doc['segments'])} segment(s)")
EOF
then pass "POST /plan 200 with a segments list"
else fail "POST /plan: status $code, body $(head -c 400 "$WORK/plan.json" 2>/dev/null)"; fi

code=$(curl -sS -m 30 -o "$WORK/bad.json" -w '%{http_code}' -H 'content-type: application/json' \
    -X POST --data "$BAD_BODY" "$BASE/plan")
if [ "$code" = 422 ] && python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$WORK/bad.json" 2>/dev/null
then pass "POST /plan with radius -1 gives 422 JSON"
else fail "bad POST /plan: status $code (want 422), body $(head -c 400 "$WORK/bad.json" 2>/dev/null)"; fi

log "container memory after those requests: $(D stats --no-stream --format '{{.MemUsage}}' "$CONTAINER" 2>/dev/null)"
uid=$(D exec "$CONTAINER" id -u 2>&1)
root_procs=$(D top "$CONTAINER" -eo uid,pid,args 2>/dev/null | awk 'NR > 1 && $1 == 0')
procs=$(D top "$CONTAINER" -eo uid,pid,args 2>/dev/null | awk 'NR > 1' | wc -l)
if [ "$uid" != 0 ] && [ -n "$uid" ] && [ -z "$root_procs" ] && [ "$procs" -gt 0 ]; then
    pass "runs as uid $uid ($procs processes, none as root)"
else
    fail "non-root check: exec id -u=$uid, root processes: $root_procs"
fi

# Docker's own HEALTHCHECK (the python -c one-liner) must report healthy too.
hs=""
limit=$(( $(date +%s) + 20 ))
while [ "$(date +%s)" -lt "$limit" ]; do
    hs=$(DT=5 D inspect -f '{{.State.Health.Status}}' "$CONTAINER" 2>/dev/null)
    [ "$hs" = healthy ] && break
    sleep 0.5
done
[ "$hs" = healthy ] && pass "docker HEALTHCHECK reports healthy" || fail "docker health status: $hs"

# --- 6. stop -----------------------------------------------------------------------------
t0=$(now)
DT=60 D stop -t 20 "$CONTAINER" >/dev/null
STOP_S=$(elapsed "$t0" "$(now)")
ec=$(D inspect -f '{{.State.ExitCode}}' "$CONTAINER" 2>/dev/null)
if [ "$ec" = 0 ] && awk -v s="$STOP_S" 'BEGIN { exit !(s < 15) }'; then
    pass "stops cleanly on SIGTERM in $STOP_S s (exit 0)"
else
    D logs "$CONTAINER" 2>&1 | tail -n 20
    fail "stop: exit code $ec after $STOP_S s"
fi
D rm -f "$CONTAINER" >/dev/null 2>&1

log "figures: image $SIZE_MB MB, build ${BUILD_S} s, start to healthy ${HEALTHY_S:-?} s (process start to healthy ${PROC_S:-?} s), stop ${STOP_S} s"
# The EXIT trap removes the container, the images and the dockerd, and prints the tally.
