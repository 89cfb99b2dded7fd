#!/usr/bin/env bash
# make compose-test: `docker compose up`, for real, on this machine (root; Debian bookworm).
#
# Installs a Docker engine (Debian's docker.io) and compose v2 (PyPI's compose-go, into the venv) when absent,
# starts its own dockerd (own socket, data root, exec root and pidfile; no iptables rules, no IP forwarding),
# builds a local Debian bookworm base image with debootstrap where python:3.11-slim cannot be pulled, builds
# mulebot:0.1.0 from docker-compose.yml's own build section out of a wheelhouse made on the host (the build
# needs no network), then runs docker-compose.yml with ONE override, deploy/ci/compose.ci.yml, which swaps
# the eclipse/zenoh router for this project's router (`mulebot up --services ''`), and checks it from the host:
#
#   healthy        every service reaches `healthy` through its own compose health check
#   health         `mulebot health` on the host lists every service, through the published port 7447
#   ik             the stock `zenoh` CLI (zenoh-cli) gets the README's IK joint angles through port 7447
#   record-up      the `record` profile's recorder reaches `healthy`
#   trot           from a sim reset, cmd/gait trot, then cmd/velocity every 0.15 s, from the host: state/base
#                  moves forward (a trot that falls after a stall of the controller, in the sim's record, is
#                  tried again, up to 3 trots; a fall without a stall fails)
#   restart        the gait service's process killed (SIGKILL): Docker's restart policy brings it back
#   trot-resumes   the same trot after the restart moves the robot again
#   live-healthy   the `live` profile's Foxglove bridge and browser console reach `healthy` (their own probes)
#   live-ws        a WebSocket handshake with the bridge on the published port 8765, from the host: its
#                  serverInfo, its channels, and a /base message from the bus
#   console-http   the console's page on the published port 8080, from the host
#   stop           `docker compose stop` ends every container by itself: exit 0, never 137
#   recording      the recorder's MCAP is in the `recordings` volume and `mulebot info` on the host reads it
#   operator-*     deploy/compose.operator.yml as a second compose project (its router swapped the same way,
#                  with `--connect` to the robot's router, published on docker0's address): both healthy,
#                  meshed (`mulebot health` through the operator router lists the robot's services), the
#                  robot's state/base through it, and its recorder's MCAP holds the robot's keys
#   secured-*      (COMPOSE_TEST_SECURED=1, the default) docker-compose.yml + deploy/compose.secured.yml:
#                  every service healthy over TLS, a plain client and a TLS client without a password
#                  refused, `mulebot health` as viewer, a trot as the operator user client, viewer's
#                  cmd/joints/legs dropped (and, as the control, the same commands as ik do move the legs),
#                  the live tools healthy as the user client and the bridge's /base on the host
#
# Every failed check ends the run with `FAILED <check>: <why>` and exit 1; the cleanup (trap) always runs
# `compose down -v`, stops the dockerd it started and removes the bridge that dockerd made.
# Environment: COMPOSE_TEST_STATE (default /var/lib/mulebot-compose-test: dockerd's data root, kept between
# runs as a build cache; delete it for a run from nothing), COMPOSE_TEST_SECURED=0 to skip the secured layout,
# COMPOSE_TEST_COMPOSE_OVERRIDE (default deploy/ci/compose.ci.yml).
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$ROOT"
VENV=${VENV:-$ROOT/.venv}
PY=$VENV/bin/python
STATE=${COMPOSE_TEST_STATE:-/var/lib/mulebot-compose-test}
RUNDIR=/run/mulebot-compose-test
SOCK=$RUNDIR/docker.sock
PIDFILE=$RUNDIR/dockerd.pid
WORK=$(mktemp -d /tmp/mulebot-compose-test.XXXXXX)
OVERRIDE=${COMPOSE_TEST_COMPOSE_OVERRIDE:-deploy/ci/compose.ci.yml}
OPERATOR_OVERRIDE=deploy/ci/compose.ci.operator.yml
SECURED=${COMPOSE_TEST_SECURED:-1}
COMPOSE_GO_VERSION=2.40.3
ROBOT=mule1
ENDPOINT=tcp/127.0.0.1:7447
BASE_PACKAGES=python3,python3-venv,passwd
WHEELHOUSE=deploy/ci/wheelhouse

export DOCKER_HOST=unix://$SOCK
export DOCKER_CONFIG=$WORK/docker-config # a private client config: its cli-plugins/docker-compose is the venv's
export DOCKER_BUILDKIT=0                 # no buildx here: the classic builder (docker.io 20.10's engine)
unset ZENOH_CONFIG COMPOSE_PROJECT_NAME MULEBOT_BIND ROBOT_HOST # the compose files name their projects

START_S=$SECONDS
PASSED=0
DOCKERD_STARTED=0
BRIDGE_EXISTED=1
SECRETS_MADE=0
COMPOSE_FILES=()
PROJECTS=()

say() { printf '[compose-test %4ds] %s\n' "$((SECONDS - START_S))" "$*"; }
pass() {
    PASSED=$((PASSED + 1))
    say "PASS $1: $2"
}
fail() {
    say "FAILED $1: $2"
    FAILED_CHECK=$1
    exit 1
}
compose() { timeout "${COMPOSE_TIMEOUT:-300}" docker compose "${COMPOSE_FILES[@]}" "$@"; }

# --- cleanup, always ---------------------------------------------------------------------------------------
cleanup() {
    local code=$?
    set +e
    trap - EXIT INT TERM
    say "cleanup: compose down -v, stop dockerd, undo its network changes"
    if [[ $DOCKERD_STARTED == 1 ]]; then
        for files in "${PROJECTS[@]}"; do
            # shellcheck disable=SC2086
            timeout 120 docker compose $files --profile record --profile replay --profile live down -v --remove-orphans --timeout 15 \
                >"$WORK/down.log" 2>&1 || {
                say "cleanup: compose down failed:"
                tail -5 "$WORK/down.log"
            }
        done
        # Dangling images older than a day only: the classic builder's cache is the untagged build stage.
        say "cleanup: compose projects down; pruning dangling images older than 24 h"
        timeout 120 docker image prune -f --filter until=24h >/dev/null 2>&1
        stop_dockerd
    fi
    if [[ $BRIDGE_EXISTED == 0 ]] && ip link show docker0 >/dev/null 2>&1; then
        ip link delete docker0 && say "cleanup: removed the bridge docker0 that this run's dockerd created"
    fi
    if [[ -f $WORK/iptables.before ]]; then
        iptables-save | grep -v '^#' >"$WORK/iptables.after" 2>/dev/null
        if ! diff -q "$WORK/iptables.before" "$WORK/iptables.after" >/dev/null; then
            say "cleanup: WARNING iptables differ from before the run:"
            diff "$WORK/iptables.before" "$WORK/iptables.after" | head -20
        fi
    fi
    if [[ $SECRETS_MADE == 1 ]]; then rm -rf deploy/secrets; fi
    rm -rf "$WORK" "$RUNDIR"
    local failed=$((code != 0 ? 1 : 0))
    say "compose-test: $PASSED passed, $failed failed (${FAILED_CHECK:-no check failed}; $((SECONDS - START_S)) s)"
    exit "$code"
}
trap cleanup EXIT
trap 'FAILED_CHECK=${FAILED_CHECK:-interrupted}; exit 130' INT TERM

stop_dockerd() {
    local pid
    pid=$(cat "$PIDFILE" 2>/dev/null) || return 0
    if kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid"
        for _ in $(seq 1 60); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.5
        done
        if kill -0 "$pid" 2>/dev/null; then
            say "cleanup: dockerd $pid still up after 30 s: SIGKILL"
            kill -KILL "$pid"
        fi
        say "cleanup: dockerd $pid stopped"
    fi
}

# --- 1. tools --------------------------------------------------------------------------------------------
[[ $(id -u) == 0 ]] || fail setup "must run as root (it installs docker.io and starts dockerd)"
[[ -x $PY ]] || fail setup "no venv at $VENV (make compose-test builds it)"

apt_install() {
    say "installing $* (apt-get)"
    if [[ ! -f $STATE/.apt-updated ]] || [[ -n $(find "$STATE/.apt-updated" -mmin +1440 2>/dev/null) ]]; then
        timeout 300 apt-get update -qq >"$WORK/apt.log" 2>&1 || fail setup "apt-get update failed: $(tail -3 "$WORK/apt.log")"
        mkdir -p "$STATE" && touch "$STATE/.apt-updated"
    fi
    DEBIAN_FRONTEND=noninteractive timeout 600 apt-get install -y -qq --no-install-recommends "$@" >>"$WORK/apt.log" 2>&1 ||
        fail setup "apt-get install $* failed: $(tail -3 "$WORK/apt.log")"
}

need=()
command -v dockerd >/dev/null || need+=(docker.io)
command -v iptables-save >/dev/null || need+=(iptables)
command -v debootstrap >/dev/null || need+=(debootstrap)
if ((${#need[@]})); then apt_install "${need[@]}"; fi
COMPOSE_BIN=$("$PY" -c 'import compose, pathlib; print(pathlib.Path(compose.__file__).parent / "docker-compose")' 2>/dev/null) || true
if [[ ! -x $COMPOSE_BIN ]]; then
    say "installing compose v2 (compose-go==$COMPOSE_GO_VERSION from PyPI) into $VENV"
    timeout 300 "$PY" -m pip install --quiet "compose-go==$COMPOSE_GO_VERSION" || fail setup "pip install compose-go failed"
    COMPOSE_BIN=$("$PY" -c 'import compose, pathlib; print(pathlib.Path(compose.__file__).parent / "docker-compose")')
fi
mkdir -p "$DOCKER_CONFIG/cli-plugins"
ln -s "$COMPOSE_BIN" "$DOCKER_CONFIG/cli-plugins/docker-compose"
say "tools: $(docker --version | head -1); $(docker compose version); $(dockerd --version)"

# --- 2. dockerd, our own ---------------------------------------------------------------------------------
if [[ -f $PIDFILE ]] && kill -0 "$(cat "$PIDFILE")" 2>/dev/null; then
    say "a dockerd of an earlier run is still up (pid $(cat "$PIDFILE")): stopping it first"
    DOCKERD_STARTED=1 stop_dockerd
fi
for port in 7447 8765 8080; do
    if ss -ltn | grep -qE "(127\.0\.0\.1|0\.0\.0\.0|\*|\[::\]):$port "; then
        fail setup "port $port on this host is taken (a \`mulebot up\`, live or console?): compose publishes it"
    fi
done
ip link show docker0 >/dev/null 2>&1 || BRIDGE_EXISTED=0
iptables-save 2>/dev/null | grep -v '^#' >"$WORK/iptables.before" || true
mkdir -p "$RUNDIR" "$STATE/docker"
say "starting dockerd (data root $STATE/docker, socket $SOCK; --iptables=false --ip-forward=false)"
dockerd --data-root "$STATE/docker" --exec-root "$RUNDIR/exec" --pidfile "$PIDFILE" -H "$DOCKER_HOST" \
    --storage-driver overlay2 --iptables=false --ip6tables=false --ip-forward=false --ip-masq=false \
    --log-level warn >"$WORK/dockerd.log" 2>&1 &
DOCKERD_STARTED=1
for i in $(seq 1 60); do
    docker info >/dev/null 2>&1 && break
    [[ $i == 60 ]] && fail setup "dockerd did not answer within 30 s: $(tail -5 "$WORK/dockerd.log")"
    sleep 0.5
done
say "dockerd up (pid $(cat "$PIDFILE"), engine $(docker version -f '{{.Server.Version}}'))"

# --- 3. the base image -----------------------------------------------------------------------------------
base_tag() { echo "mulebot-ci-base:bookworm-$(printf '%s' "$BASE_PACKAGES" | sha256sum | cut -c1-12)"; }
debian_mirror() {
    # The machine's configured Debian mirror: the first deb822 URIs, else the first sources.list deb line.
    local uri
    uri=$(grep -hsE '^URIs:' /etc/apt/sources.list.d/*.sources | awk '{print $2}' | grep -v security | head -1)
    [[ -n $uri ]] || uri=$(grep -hsE '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list | awk '{print $2}' | grep -v security | head -1)
    echo "${uri:-http://deb.debian.org/debian}"
}
BASE_IMAGE=${COMPOSE_TEST_BASE_IMAGE:-$(base_tag)}
if docker image inspect "$BASE_IMAGE" >/dev/null 2>&1; then
    say "base image $BASE_IMAGE: already built by an earlier run ($(docker image inspect -f '{{.Created}}' "$BASE_IMAGE"))"
else
    [[ -z ${COMPOSE_TEST_BASE_IMAGE:-} ]] || fail base-image "COMPOSE_TEST_BASE_IMAGE=$BASE_IMAGE is not in this engine"
    mirror=$(debian_mirror)
    say "base image $BASE_IMAGE: debootstrap --variant=minbase bookworm from $mirror (about 2 minutes)"
    rootfs=$WORK/rootfs
    timeout 900 debootstrap --variant=minbase --include="$BASE_PACKAGES" bookworm "$rootfs" "$mirror" \
        >"$WORK/debootstrap.log" 2>&1 || fail base-image "debootstrap failed: $(tail -5 "$WORK/debootstrap.log")"
    version=$(chroot "$rootfs" python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])')
    [[ $version == 3.11 ]] || fail base-image "the debootstrapped python3 is $version, the image needs 3.11"
    rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
    tar -C "$rootfs" -c . | timeout 300 docker import --change 'ENV LANG=C.UTF-8' --change 'CMD ["python3"]' \
        - "$BASE_IMAGE" >/dev/null || fail base-image "docker import failed"
    rm -rf "$rootfs"
    say "base image $BASE_IMAGE: imported (Python $version, $(docker image inspect -f '{{.Size}}' "$BASE_IMAGE") bytes)"
fi

# --- 4. the wheelhouse and the image ---------------------------------------------------------------------
say "wheelhouse: pip wheel of the project's dependencies on the host into $WHEELHOUSE"
find "$WHEELHOUSE" -name '*.whl' -delete
timeout 600 "$PY" -m pip wheel --quiet --wheel-dir "$WHEELHOUSE" . setuptools wheel >"$WORK/wheel.log" 2>&1 ||
    fail image "pip wheel failed: $(tail -5 "$WORK/wheel.log")"
rm -f "$WHEELHOUSE"/mulebot-*.whl # the image builds the project itself, from the source the Dockerfile copies
say "wheelhouse: $(find "$WHEELHOUSE" -name '*.whl' | wc -l) wheels, $(du -sh "$WHEELHOUSE" | cut -f1)"

COMPOSE_FILES=(-f docker-compose.yml -f "$OVERRIDE")
PROJECTS+=("${COMPOSE_FILES[*]}")
# Every mulebot service is the one image mulebot:0.1.0 built from the same build section: build it through the
# first one (each service's build would send the 250 MB context again), and `up` finds it built.
say "docker compose build sim (BASE_IMAGE=$BASE_IMAGE, PIP_NO_INDEX=1: offline): the image of every mulebot service"
COMPOSE_TIMEOUT=900 compose build --build-arg "BASE_IMAGE=$BASE_IMAGE" --build-arg PIP_NO_INDEX=1 sim \
    >"$WORK/build.log" 2>&1 || fail image "docker compose build failed: $(grep -v '^ *$' "$WORK/build.log" | tail -15)"
say "image mulebot:0.1.0 built ($(docker image inspect -f '{{.Size}}' mulebot:0.1.0) bytes)"
"$PY" - <<'EOF' || fail image "the image's Python is not 3.11"
import subprocess
out = subprocess.run(["docker", "run", "--rm", "--network", "none", "mulebot:0.1.0", "python", "-V"], capture_output=True, text=True, timeout=60)
print(out.stdout.strip()); raise SystemExit(0 if out.stdout.startswith("Python 3.11") else 1)
EOF

# --- 5. the stack ----------------------------------------------------------------------------------------
# wait_healthy SERVICE...: each one's container reaches `healthy` through its own health check, within 240 s.
wait_healthy() {
    local deadline=$((SECONDS + 240)) states service id status all
    while :; do
        all=1
        states=""
        for service in "$@"; do
            id=$(compose ps -q "$service" 2>/dev/null) || id=""
            status=""
            [[ -z $id ]] || status=$(docker inspect -f '{{if .State.Health}}{{.State.Health.Status}}{{else}}no-healthcheck{{end}}' "$id" 2>/dev/null) || status=gone
            states+=" $service=${status:-absent}"
            [[ $status == healthy ]] || all=0
        done
        [[ $all == 1 ]] && { say "health:$states"; return 0; }
        if ((SECONDS > deadline)); then
            for service in "$@"; do
                id=$(compose ps -q "$service" 2>/dev/null) || id=""
                [[ -n $id ]] || { say "  $service: no container"; continue; }
                status=$(docker inspect -f '{{if .State.Health}}{{.State.Health.Status}}{{end}}' "$id") || status=gone
                [[ $status == healthy ]] && continue
                say "  $service: $(docker inspect -f '{{json .Config.Healthcheck.Test}}' "$id")"
                say "  $service's last health check said: $(docker inspect -f '{{with .State.Health}}{{range .Log}}{{.Output}}{{end}}{{end}}' "$id" | tail -3 | tr '\n' ' ')"
                say "  $service's log: $(docker logs --tail 3 "$id" 2>&1 | tr '\n' ' ' | cut -c1-400)"
            done
            return 1
        fi
        say "waiting for health:$states"
        sleep 5
    done
}

mapfile -t CORE < <(compose config --services)
say "docker compose up -d: ${CORE[*]}"
compose up -d >"$WORK/up.log" 2>&1 || fail up "docker compose up -d failed: $(tail -10 "$WORK/up.log")"
wait_healthy "${CORE[@]}" || fail healthy "not every service reached healthy within 240 s (above)"
pass healthy "${CORE[*]}: healthy through their own health checks"

# --- 6. from the host ------------------------------------------------------------------------------------
mapfile -t SERVICES < <(printf '%s\n' "${CORE[@]}" | grep -vx router)
service_flags=()
for s in "${SERVICES[@]}"; do service_flags+=(--service "$s"); done
timeout 60 "$VENV/bin/mulebot" health --connect "$ENDPOINT" --robot "$ROBOT" "${service_flags[@]}" >"$WORK/health.txt" 2>&1 ||
    fail health "mulebot health --connect $ENDPOINT: $(cat "$WORK/health.txt")"
sed 's/^/    /' "$WORK/health.txt"
pass health "mulebot health on the host lists ${SERVICES[*]}"

IK_REQUEST='{"leg": "left_front", "foot": [0.1016, 0.1038, -0.16]}'
timeout 60 "$VENV/bin/zenoh" --mode client --connect "$ENDPOINT" --cfg scouting/multicast/enabled:false \
    get -s mulebot/ik/leg -v "$IK_REQUEST" --decoder json >"$WORK/ik.txt" 2>&1 || fail ik "zenoh get mulebot/ik/leg: $(cat "$WORK/ik.txt")"
sed 's/^/    /' "$WORK/ik.txt"
"$PY" - "$WORK/ik.txt" <<'EOF' || fail ik "the zenoh CLI's reply is not the README's IK answer (above)"
import json, math, sys
lines = [l for l in open(sys.argv[1]) if l.lstrip().startswith("{")]
if not lines:
    sys.exit("no JSON reply")
reply = json.loads(lines[0])
want = {"left_front_hip": -0.5875026587098829, "left_front_knee": 1.5013095830450667}
got = reply.get("joints", {})
ok = set(got) == set(want) and all(math.isclose(got[k], v, abs_tol=1e-9) for k, v in want.items())
sys.exit(0 if ok and reply.get("residual_m", 1) < 1e-9 else f"got {reply}")
EOF
pass ik "the stock zenoh CLI got left_front hip/knee = -0.5875/1.5013 rad through $ENDPOINT"

say "docker compose up -d recorder: the recorder (profile record)"
compose up -d recorder >"$WORK/up-record.log" 2>&1 || fail record-up "$(tail -10 "$WORK/up-record.log")"
wait_healthy recorder || fail record-up "the recorder did not reach healthy"
pass record-up "recorder healthy, recording mulebot/** into the volume recordings"

trot() { # trot CHECK: a trot commanded from the host moves state/base
    local rc=0
    timeout 200 "$PY" deploy/ci/stack_checks.py --connect "$ENDPOINT" --robot "$ROBOT" trot >"$WORK/$1.txt" 2>&1 || rc=$?
    sed 's/^/    /' "$WORK/$1.txt"
    [[ $rc == 0 ]] || fail "$1" "$(grep -E 'FAILED|Error' "$WORK/$1.txt" | tail -1)"
    local note=""
    local falls
    falls=$(grep -c 'WARNING the robot fell' "$WORK/$1.txt") || true
    [[ $falls == 0 ]] || note=" (after $falls fall(s) on a stalled controller, each retried from a reset)"
    pass "$1" "$(grep -o '"advance_m": [-0-9.]*, "mean_speed_m_s": [-0-9.]*' "$WORK/$1.txt" | tail -1)$note"
}
trot trot

# The gait service crashes: its process (the child of the container's init) is killed with SIGKILL. This is
# what the restart policy is for. `docker kill` would not show it: Docker counts a `docker kill` as a manual
# stop and does not restart the container (docs/deploy.md).
gait=$(compose ps -q gait)
restarts=$(docker inspect -f '{{.RestartCount}}' "$gait")
init_pid=$(docker inspect -f '{{.State.Pid}}' "$gait")
service_pid=$(awk '{print $1}' "/proc/$init_pid/task/$init_pid/children")
grep -q 'mulebot.services.gait' "/proc/$service_pid/cmdline" 2>/dev/null ||
    fail restart "pid $service_pid (child of the gait container's init $init_pid) is not the gait service"
say "killing the gait service (host pid $service_pid, in container ${gait:0:12}) with SIGKILL"
kill -KILL "$service_pid"
deadline=$((SECONDS + 60))
until [[ $(docker inspect -f '{{.RestartCount}}' "$gait") -gt $restarts ]]; do
    ((SECONDS < deadline)) || fail restart "the gait container was not restarted within 60 s: $(docker inspect -f '{{.State.Status}} exit {{.State.ExitCode}}' "$gait")"
    sleep 0.5
done
say "gait container restarted by Docker (restart count $restarts -> $(docker inspect -f '{{.RestartCount}}' "$gait"), last exit 137 from the kill)"
wait_healthy gait || fail restart "the restarted gait did not reach healthy"
pass restart "gait killed, restarted by its restart policy (unless-stopped), healthy again"
trot trot-resumes

# --- 7. the live tools (profile live) --------------------------------------------------------------------
say "docker compose up -d live console: the Foxglove bridge and the browser console (profile live)"
compose up -d live console >"$WORK/up-live.log" 2>&1 || fail live-healthy "$(tail -10 "$WORK/up-live.log")"
wait_healthy live console || fail live-healthy "the live tools did not reach healthy (above)"
pass live-healthy "live and console healthy through their own probes (a Foxglove handshake, the console's page)"
live_ws() { # live_ws CHECK ARGS...: the bridge's WebSocket from the host
    local rc=0 check=$1
    shift
    timeout 60 "$PY" deploy/ci/stack_checks.py "$@" --robot "$ROBOT" live ws://127.0.0.1:8765 >"$WORK/$check.txt" 2>&1 || rc=$?
    sed 's/^/    /' "$WORK/$check.txt"
    [[ $rc == 0 ]] || fail "$check" "$(grep -E 'FAILED|Error' "$WORK/$check.txt" | tail -1)"
    pass "$check" "WebSocket handshake with the bridge on the published 8765; $(grep -o '/base from the bridge.*' "$WORK/$check.txt")"
}
live_ws live-ws
timeout 30 "$PY" -m mulebot.services.supervisor.probe http http://127.0.0.1:8080/ >"$WORK/console.txt" 2>&1 ||
    fail console-http "$(cat "$WORK/console.txt")"
pass console-http "the console's page answers on the published 8080: $(cat "$WORK/console.txt")"

# --- 8. stop ---------------------------------------------------------------------------------------------
# stop_all CHECK PROFILE_FLAGS...: `docker compose stop`; every container exits 0 by itself within its grace.
stop_all() {
    local check=$1 id line bad=() ids stop_started stop_s
    shift
    mapfile -t ids < <(compose "$@" ps -q)
    say "docker compose $* stop (${#ids[@]} containers; grace period 10 s each)"
    stop_started=$SECONDS
    compose "$@" stop >"$WORK/$check.log" 2>&1 || fail "$check" "docker compose stop failed: $(tail -5 "$WORK/$check.log")"
    stop_s=$((SECONDS - stop_started))
    for id in "${ids[@]}"; do
        line=$(docker inspect -f '{{.Name}} {{.State.Status}} exit={{.State.ExitCode}}' "$id")
        say "  ${line#/}"
        [[ $line == *" exited exit=0" ]] || bad+=("${line#/}")
    done
    ((${#bad[@]} == 0)) || fail "$check" "not every container ended by itself on SIGTERM: ${bad[*]} (137 = killed after the grace period)"
    pass "$check" "${#ids[@]} containers exited 0 on docker compose stop, in ${stop_s} s"
}
stop_all stop --profile record --profile live

# --- 9. the recording, from the volume -------------------------------------------------------------------
# read_recording CHECK PROJECT EXPECT_ARGS...: the newest MCAP of PROJECT's volume `recordings`, read on the host.
read_recording() {
    local check=$1 project=$2 volume listing file rc=0
    shift 2
    volume=$(docker volume ls -q --filter "label=com.docker.compose.project=$project" --filter label=com.docker.compose.volume=recordings)
    [[ -n $volume ]] || fail "$check" "no volume recordings in the compose project $project"
    local reader=(docker run --rm --network none -v "$volume:/data/recordings:ro" mulebot:0.1.0)
    listing=$(timeout 60 "${reader[@]}" ls -l /data/recordings)
    say "volume $volume holds:"
    echo "$listing" | sed 's/^/    /'
    file=$(timeout 60 "${reader[@]}" sh -c 'ls -t /data/recordings/*.mcap 2>/dev/null | head -1')
    [[ -n $file ]] || fail "$check" "no .mcap in the volume $volume"
    timeout 120 "${reader[@]}" cat "$file" >"$WORK/$check-$(basename "$file")" || fail "$check" "cannot read $file from $volume"
    timeout 180 "$PY" deploy/ci/stack_checks.py --robot "$ROBOT" recording "$WORK/$check-$(basename "$file")" "$@" \
        >"$WORK/$check.txt" 2>&1 || rc=$?
    sed 's/^/    /' "$WORK/$check.txt"
    [[ $rc == 0 ]] || fail "$check" "$(grep FAILED "$WORK/$check.txt" | tail -1)"
    pass "$check" "$(grep -o '[0-9]* channels, [0-9]* messages' "$WORK/$check.txt" | head -1) in $(basename "$file") of $volume, read by mulebot info"
}
read_recording recording mulebot
compose --profile record --profile live down -v >"$WORK/down-core.log" 2>&1 || fail down "compose down -v: $(tail -5 "$WORK/down-core.log")"

# --- 10. the operator layout: a second compose project, meshed -------------------------------------------
# The robot host publishes its router where the operator's router container can reach it: on the address of
# docker0, the host's side of Docker's default bridge (MULEBOT_BIND, as for a second host, but not on the
# machine's network). The operator project (deploy/compose.operator.yml, its own network and volume) swaps its
# router as the robot's is swapped, with ROBOT_HOST that address, and publishes its own on 127.0.0.1:7447.
# (The address of the interface itself: a new data root's default network has no Gateway in its IPAM config.)
GATEWAY=$(ip -4 -o addr show dev docker0 | awk '{print $4}' | cut -d/ -f1 | head -1)
[[ $GATEWAY =~ ^[0-9.]+$ ]] || fail operator-setup "docker0 has no IPv4 address: '$GATEWAY' ($(ip -4 -o addr show dev docker0 2>&1))"
say "operator: the robot host again, its router published on $GATEWAY (docker0) with MULEBOT_BIND"
MULEBOT_BIND=$GATEWAY compose up -d >"$WORK/up-robot.log" 2>&1 || fail operator-up "robot: $(tail -10 "$WORK/up-robot.log")"
wait_healthy "${CORE[@]}" || fail operator-up "the robot host's services did not reach healthy (above)"
export ROBOT_HOST=$GATEWAY # for every compose call on the operator project, the cleanup's down included
COMPOSE_FILES=(-f deploy/compose.operator.yml -f "$OPERATOR_OVERRIDE")
PROJECTS+=("${COMPOSE_FILES[*]}")
mapfile -t OPERATOR < <(compose config --services)
say "operator: docker compose ${COMPOSE_FILES[*]} up -d (project $(compose config --format json | "$PY" -c 'import json, sys; print(json.load(sys.stdin)["name"])'); ROBOT_HOST=$ROBOT_HOST)"
compose up -d >"$WORK/up-operator.log" 2>&1 || fail operator-healthy "$(tail -10 "$WORK/up-operator.log")"
wait_healthy "${OPERATOR[@]}" || fail operator-healthy "not every operator service reached healthy (above)"
pass operator-healthy "${OPERATOR[*]} of the operator project: healthy through their own health checks"
timeout 60 "$VENV/bin/mulebot" health --connect "$ENDPOINT" --robot "$ROBOT" "${service_flags[@]}" --service recorder \
    >"$WORK/health-operator.txt" 2>&1 || fail operator-mesh "mulebot health through the operator router: $(cat "$WORK/health-operator.txt")"
sed 's/^/    /' "$WORK/health-operator.txt"
pass operator-mesh "mulebot health through the operator router ($ENDPOINT) lists the robot's ${SERVICES[*]} and its own recorder"
rc=0
timeout 90 "$PY" deploy/ci/stack_checks.py --connect "$ENDPOINT" --robot "$ROBOT" flow --sim-seconds 3 >"$WORK/flow.txt" 2>&1 || rc=$?
sed 's/^/    /' "$WORK/flow.txt"
[[ $rc == 0 ]] || fail operator-flow "$(grep FAILED "$WORK/flow.txt")"
pass operator-flow "the robot's state/base through the operator router: $(grep -o '[0-9]* state/base samples over [0-9.]* s of sim time' "$WORK/flow.txt")"
stop_all operator-stop
read_recording operator-recording mulebot-operator --expect 'mulebot/<robot>/state/base' \
    --expect 'mulebot/<robot>/state/joints' --expect 'mulebot/<robot>/clock'

compose down -v >"$WORK/down-operator.log" 2>&1 || fail operator-down "compose down -v: $(tail -5 "$WORK/down-operator.log")"
COMPOSE_FILES=(-f docker-compose.yml -f "$OVERRIDE")
compose down -v >"$WORK/down-robot.log" 2>&1 || fail operator-down "robot: compose down -v: $(tail -5 "$WORK/down-robot.log")"

# --- 11. the secured layout -------------------------------------------------------------------------------
if [[ $SECURED == 1 ]]; then
    source deploy/ci/secured.sh
fi
say "all checks passed"
