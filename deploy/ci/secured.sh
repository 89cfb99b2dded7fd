# Sourced by deploy/ci/compose_test.sh (its functions and variables): the secured layout,
# docker-compose.yml + deploy/compose.secured.yml, with the router swapped as in the core run
# (deploy/ci/compose.ci.yml, and deploy/ci/compose.ci.secured.yml for the secured router config).

COMPOSE_FILES=(-f docker-compose.yml -f deploy/compose.secured.yml -f "$OVERRIDE" -f deploy/ci/compose.ci.secured.yml)
PROJECTS+=("${COMPOSE_FILES[*]}")
TLS_ENDPOINT=tls/127.0.0.1:7447

if [[ -e deploy/secrets ]]; then
    say "secured: using the deploy/secrets that is already there (not overwriting it)"
else
    say "secured: deploy/setup_secrets.py (a new CA, router certificate, passwords; removed at the end)"
    SECRETS_MADE=1
    timeout 120 "$PY" deploy/setup_secrets.py >"$WORK/secrets.log" 2>&1 || fail secured-setup "setup_secrets.py: $(tail -5 "$WORK/secrets.log")"
fi
# The users' configs name the CA where the containers see it; the host's copies name it where the host does.
for user in viewer client ik; do
    [[ -f deploy/secrets/zenoh/$user.json5 ]] || fail secured-setup "no deploy/secrets/zenoh/$user.json5"
    sed "s#/etc/mulebot/secrets/#$ROOT/deploy/secrets/#g" "deploy/secrets/zenoh/$user.json5" >"$WORK/$user.json5"
done

say "secured: docker compose ${COMPOSE_FILES[*]} up -d"
compose up -d >"$WORK/up-secured.log" 2>&1 || fail secured-up "docker compose up -d: $(tail -10 "$WORK/up-secured.log")"
wait_healthy "${CORE[@]}" || fail secured-healthy "not every service reached healthy in the secured layout (above)"
pass secured-healthy "${CORE[*]}: healthy, each service logged in as itself over TLS"

secured_check() { # secured_check NAME USER ARGS...: stack_checks.py as USER ('-' for none) over TLS
    local name=$1 user=$2 rc=0
    shift 2
    local who=(--connect "$TLS_ENDPOINT")
    [[ $user == - ]] || who+=(--config "$WORK/$user.json5")
    timeout 200 "$PY" deploy/ci/stack_checks.py "${who[@]}" --robot "$ROBOT" "$@" >"$WORK/$name.txt" 2>&1 || rc=$?
    sed 's/^/    /' "$WORK/$name.txt"
    [[ $rc == 0 ]] || fail "$name" "$(grep -E 'FAILED|Error' "$WORK/$name.txt" | tail -1)"
}

rc=0
timeout 60 "$PY" deploy/ci/stack_checks.py --connect "$ENDPOINT" refused >"$WORK/plain.txt" 2>&1 || rc=$?
sed 's/^/    /' "$WORK/plain.txt"
[[ $rc == 0 ]] || fail secured-tls-only "$(grep FAILED "$WORK/plain.txt")"
pass secured-tls-only "a plain tcp client on 7447 is refused"

secured_check secured-no-password viewer refused --strip-password --workdir "$WORK"
pass secured-no-password "a TLS client with the CA but no user and password is refused"

timeout 60 "$VENV/bin/mulebot" health --config "$WORK/viewer.json5" --connect "$TLS_ENDPOINT" --robot "$ROBOT" \
    "${service_flags[@]}" >"$WORK/health-secured.txt" 2>&1 || fail secured-health "mulebot health as viewer: $(cat "$WORK/health-secured.txt")"
sed 's/^/    /' "$WORK/health-secured.txt"
pass secured-health "mulebot health on the host, as viewer over TLS, lists ${SERVICES[*]}"

secured_check secured-trot client trot
pass secured-trot "the operator user client trots the robot: $(grep -o '"advance_m": [-0-9.]*' "$WORK/secured-trot.txt" | tail -1)"

secured_check secured-viewer-legs viewer forge-legs --expect still
pass secured-viewer-legs "viewer's cmd/joints/legs are dropped: $(grep -o 'largest leg joint move from rest: [0-9.]* rad' "$WORK/secured-viewer-legs.txt")"

secured_check secured-ik-control ik forge-legs --expect moved
pass secured-ik-control "the same commands as ik do move the legs: $(grep -o 'largest leg joint move from rest: [0-9.]* rad' "$WORK/secured-ik-control.txt")"

say "secured: docker compose up -d live console (profile live, logged in as client)"
compose up -d live console >"$WORK/up-secured-live.log" 2>&1 || fail secured-live "$(tail -10 "$WORK/up-secured-live.log")"
wait_healthy live console || fail secured-live "the live tools did not reach healthy in the secured layout (above)"
live_ws secured-live
compose --profile live down -v >"$WORK/down-secured.log" 2>&1 || fail secured-down "compose down -v: $(tail -5 "$WORK/down-secured.log")"
