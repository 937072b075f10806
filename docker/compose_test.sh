#!/usr/bin/env bash
# `make compose-test`: build the image and run the compose regression suite with a real Docker
# engine, on a machine that cannot pull images and must not use bridge networks.
#
#  1. installs docker.io, docker-compose and debootstrap with apt when missing;
#  2. starts `dockerd --bridge=none --iptables=false` when no engine answers (and stops it again
#     on exit, failure included);
#  3. base image: $WMDS_BASE_IMAGE if set, else Debian bookworm minbase + python3 made with
#     debootstrap and `docker import` (reused while its package list is unchanged);
#  4. builds docker/Dockerfile on it with BuildKit; the host pip's CA bundle (and its index, when
#     that is an http(s) mirror) go in as build secrets;
#  5. runs `compose up --exit-code-from regression` with the host-network override twice: the
#     shipped `urban` suite must exit 0 with a JUnit file listing every case; the same suite with
#     one impossible expectation must exit non-zero and its JUnit file must fail that case only.
#
# Outputs (JUnit, reports, logs, timings): out/compose-test/. Environment: WMDS_BASE_IMAGE,
# WMDS_IMAGE (default wmds:compose-test), WMDS_DEBIAN_MIRROR, WMDS_REGRESS_CMD (the regression
# program; by default `wmds regress` when the image has it, else docker/standin_regress.py).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
OUT=$ROOT/out/compose-test
T_START=$(date +%s)
rm -rf "$OUT"
mkdir -p "$OUT"
WORK=$(mktemp -d /tmp/wmds-compose-test.XXXXXX)
chmod 755 "$WORK"
PROJECT=wmds-compose-test
IMAGE=${WMDS_IMAGE:-wmds:compose-test}
DOCKERD_PID=""
COMPOSE=()

log() { printf '[compose-test %s] %s\n' "$(date -u +%H:%M:%S)" "$*" >&2; }
timing() { printf '%-34s %5d s\n' "$1" "$2" | tee -a "$OUT/timings.txt" >&2; }
as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

cleanup() {
    local rc=$?
    set +e
    if [ ${#COMPOSE[@]} -gt 0 ]; then
        "${COMPOSE[@]}" down -v --remove-orphans >"$OUT/compose-down.log" 2>&1
    fi
    if [ -n "$DOCKERD_PID" ]; then
        log "stopping the dockerd this script started (pid $DOCKERD_PID)"
        as_root kill "$DOCKERD_PID"
        for _ in $(seq 60); do as_root kill -0 "$DOCKERD_PID" 2>/dev/null || break; sleep 0.5; done
    fi
    [ -d "$WORK/rootfs" ] && as_root rm -rf "$WORK/rootfs"
    rm -rf "$WORK"
    timing "compose-test total (rc $rc)" $(( $(date +%s) - T_START ))
    exit "$rc"
}
trap cleanup EXIT

# ---- 1. tools ---------------------------------------------------------------------------------
t=$(date +%s)
missing=()
command -v dockerd >/dev/null || missing+=(docker.io)
command -v debootstrap >/dev/null || missing+=(debootstrap)
if ! docker compose version >/dev/null 2>&1 && ! command -v docker-compose >/dev/null; then
    missing+=(docker-compose)
fi
if [ ${#missing[@]} -gt 0 ]; then
    log "apt-get install ${missing[*]}"
    as_root apt-get update -q >"$OUT/apt.log" 2>&1
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}" \
        >>"$OUT/apt.log" 2>&1 || { tail -20 "$OUT/apt.log" >&2; exit 1; }
fi
timing "tools (apt: ${missing[*]:-none})" $(( $(date +%s) - t ))

# ---- 2. engine --------------------------------------------------------------------------------
t=$(date +%s)
if ! docker info >/dev/null 2>&1; then
    log "no Docker engine answers: starting dockerd --bridge=none --iptables=false"
    as_root dockerd --bridge=none --iptables=false --pidfile "$WORK/dockerd.pid" \
        >"$OUT/dockerd.log" 2>&1 &
    for _ in $(seq 120); do
        [ -s "$WORK/dockerd.pid" ] && DOCKERD_PID=$(cat "$WORK/dockerd.pid")
        docker info >/dev/null 2>&1 && break
        sleep 0.5
    done
    docker info >/dev/null 2>&1 || { log "dockerd did not start"; tail -20 "$OUT/dockerd.log" >&2; exit 1; }
    [ -s "$WORK/dockerd.pid" ] && DOCKERD_PID=$(cat "$WORK/dockerd.pid")
fi
timing "engine" $(( $(date +%s) - t ))

# A docker CLI that builds with BuildKit (build secrets): `docker buildx`, else a CLI with
# BuildKit built in (Debian's docker.io 20.10 client, when a newer CLI without buildx comes
# first on PATH).
BUILD=()
for cli in docker /usr/bin/docker; do
    if command -v "$cli" >/dev/null && DOCKER_BUILDKIT=1 "$cli" build --help 2>/dev/null \
            | grep -q -- '--secret'; then
        BUILD=(env DOCKER_BUILDKIT=1 "$cli" build); break
    fi
done
[ ${#BUILD[@]} -gt 0 ] || { log "no docker CLI with BuildKit (install docker-buildx)"; exit 1; }
if docker compose version >/dev/null 2>&1; then COMPOSE_BIN=(docker compose)
else COMPOSE_BIN=(docker-compose); fi

# ---- 3. base image ----------------------------------------------------------------------------
t=$(date +%s)
# python3 + venv/pip for the build, CA certificates, and the shared libraries of the SUMO wheels
BASE_PACKAGES=python3,python3-venv,ca-certificates,libatomic1,libx11-6,libxext6,libxrender1,libgl1
MIRROR=${WMDS_DEBIAN_MIRROR:-http://deb.debian.org/debian}
if [ -n "${WMDS_BASE_IMAGE:-}" ]; then
    BASE=$WMDS_BASE_IMAGE
    base_how="given"
else
    BASE=wmds-base:bookworm-$(printf '%s %s' "$BASE_PACKAGES" "$MIRROR" | sha256sum | cut -c1-12)
    base_how="reused"
    if ! docker image inspect "$BASE" >/dev/null 2>&1; then
        base_how="debootstrap"
        log "building $BASE with debootstrap (bookworm minbase + $BASE_PACKAGES)"
        as_root debootstrap --variant=minbase --include="$BASE_PACKAGES" bookworm \
            "$WORK/rootfs" "$MIRROR" >"$OUT/debootstrap.log" 2>&1 \
            || { tail -20 "$OUT/debootstrap.log" >&2; exit 1; }
        as_root sh -c "rm -rf '$WORK'/rootfs/var/cache/apt/archives/*.deb '$WORK'/rootfs/var/lib/apt/lists/*"
        as_root tar -C "$WORK/rootfs" -c . | docker import -c 'CMD ["/bin/bash"]' - "$BASE" >/dev/null
        as_root rm -rf "$WORK/rootfs"
    fi
fi
timing "base image $BASE ($base_how)" $(( $(date +%s) - t ))

# ---- 4. project image -------------------------------------------------------------------------
t=$(date +%s)
# The CA bundle and index the host's pip uses (environment first, then pip's configuration).
pip_get() { python3 -m pip config get "global.$1" 2>/dev/null || true; }
CERT=${PIP_CERT:-$(pip_get cert)}
CERT=${CERT:-${REQUESTS_CA_BUNDLE:-${SSL_CERT_FILE:-}}}
secrets=()
if [ -n "$CERT" ] && [ -s "$CERT" ]; then
    secrets+=(--secret "id=pip_cert,src=$CERT")
fi
INDEX=${PIP_INDEX_URL:-$(pip_get index-url)}
EXTRA=${PIP_EXTRA_INDEX_URL:-$(pip_get extra-index-url)}
EXTRA=$(printf '%s\n' $EXTRA | grep -E '^https?://' | tr '\n' ' ' || true)  # file:// is host-only
if [[ "$INDEX" =~ ^https?:// ]] || [ -n "$EXTRA" ]; then
    umask 077
    { echo "[global]"
      [[ "$INDEX" =~ ^https?:// ]] && echo "index-url = $INDEX"
      [ -n "$EXTRA" ] && echo "extra-index-url = $EXTRA"
      true; } >"$WORK/pip.conf"
    umask 022
    secrets+=(--secret "id=pip_conf,src=$WORK/pip.conf")
fi
log "building $IMAGE on $BASE (pip CA: ${CERT:-pip default}; index: ${INDEX:-PyPI}${EXTRA:+ + $EXTRA})"
"${BUILD[@]}" --progress=plain --network host "${secrets[@]}" --build-arg "BASE_IMAGE=$BASE" \
    -f docker/Dockerfile -t "$IMAGE" . >"$OUT/build.log" 2>&1 \
    || { tail -40 "$OUT/build.log" >&2; exit 1; }
timing "image build $IMAGE" $(( $(date +%s) - t ))

# ---- 5. the compose suite, twice --------------------------------------------------------------
# The regression program: $WMDS_REGRESS_CMD if set, else the image's own `wmds regress`, else
# the stand-in docker/standin_regress.py (mounted). A real program runs the suite the image
# ships (scenarios/suites/urban.toml and its baseline); the stand-in a suite of the same cases
# in the subset of the format it reads.
if [ -n "${WMDS_REGRESS_CMD:-}" ]; then
    MODE=custom
elif docker run --rm --network none "$IMAGE" wmds regress --help >/dev/null 2>&1; then
    MODE=real
else
    MODE=standin
fi
mkdir -p "$WORK/suites"
chmod 755 "$WORK/suites"
if [ "$MODE" != standin ]; then
    for f in urban.toml urban.json; do
        docker run --rm --network none "$IMAGE" python3 -c \
            "import sys; from plant.resources import package_path; \
sys.stdout.write(package_path('scenarios', 'suites', '$f').read_text())" >"$WORK/suites/$f" \
            || { log "the image ships no scenarios/suites/$f"; exit 1; }
    done
    SUITE_OK=urban  # by name: the copy installed in the image
else
    # the urban matrix (every SUMO and highway-env scenario x dynCLC, kinOLC) with the
    # scenario library's own bounds, in the suite format of `wmds regress`
    docker run --rm --network none "$IMAGE" wmds scenarios --json >"$WORK/scenarios.json"
    python3 - "$WORK/scenarios.json" >"$WORK/suites/urban.toml" <<'EOF'
import json, sys
rows = json.load(open(sys.argv[1]))
rows = rows.get("scenarios", rows) if isinstance(rows, dict) else rows
names = [r["name"] for r in rows if r.get("source") in ("sumo", "highway-env")]
assert names, rows
print('[suite]\nname = "urban"\n\n[suite.expect]\n"finite" = { equals = true }\n'
      '"reference.jerk_p99_abs" = { max = 10.0 }\n"reference.yaw_acc_max_abs" = { max = 3.0 }\n')
for name in names:
    for setup in ("dynCLC", "kinOLC"):
        print(f'[[case]]\nscenario = "{name}"\nsetup = "{setup}"\n')
EOF
    SUITE_OK=/suites/urban.toml
fi
# the same suite with one impossible expectation (an RMS lateral error of exactly zero) added to
# its first case that has no `expect` of its own; the baseline stays valid (same cases)
mkdir -p "$WORK/suites-bad"
chmod 755 "$WORK/suites-bad"
[ -f "$WORK/suites/urban.json" ] && cp "$WORK/suites/urban.json" "$WORK/suites-bad/"
BAD_CASE=$(python3 - "$WORK/suites/urban.toml" "$WORK/suites-bad/urban.toml" <<'EOF'
import sys, tomllib
src, dst = sys.argv[1], sys.argv[2]
text = open(src).read()
cases = tomllib.loads(text)["case"]
n = next(i for i, c in enumerate(cases) if "expect" not in c)
lines, seen, out = text.splitlines(), -1, []
for line in lines:
    out.append(line)
    if line.strip() == "[[case]]":
        seen += 1
        if seen == n:
            out.append('expect = { "errors.ay.rms" = { max = 0.0 } }  # impossible')
open(dst, "w").write("\n".join(out) + "\n")
c = cases[n]
print(c.get("name", f"{c['scenario']}/{c['setup']}"))
EOF
)
log "regression program: $MODE; impossible expectation in case $BAD_CASE"

API_KEY=$(od -An -N16 -tx1 /dev/urandom | tr -d ' \n')
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export WMDS_API_KEY=$API_KEY WMDS_IMAGE=$IMAGE WMDS_PORT=$PORT WMDS_MAX_WORKERS=2
if [ "$MODE" = standin ]; then
    export WMDS_REGRESS_CMD="python3 /opt/standin_regress.py"
fi

run_suite() {  # run_suite LABEL SUITE_DIR SUITE_ARG -> compose's exit code
    local label=$1 suites=$2 suite=$3 reports=$OUT/$1 t rc
    mkdir -p "$reports"
    chmod 777 "$reports"  # written by the image's uid 1000
    cat >"$WORK/compose.$label.yml" <<EOF
services:
  regression:
    volumes:
      - $suites:/suites:ro
      - $ROOT/docker/standin_regress.py:/opt/standin_regress.py:ro
EOF
    COMPOSE=("${COMPOSE_BIN[@]}" -p "$PROJECT" -f docker/docker-compose.yml
             -f docker/docker-compose.host.yml -f "$WORK/compose.$label.yml")
    t=$(date +%s)
    set +e
    WMDS_REPORTS=$reports WMDS_SUITE=$suite \
        "${COMPOSE[@]}" up --no-build --exit-code-from regression >"$OUT/compose-$label.log" 2>&1
    rc=$?
    set -e
    "${COMPOSE[@]}" down --remove-orphans >>"$OUT/compose-$label.log" 2>&1 || true
    timing "compose run '$label' (exit $rc)" $(( $(date +%s) - t ))
    return $rc
}

rc_ok=0; run_suite shipped "$WORK/suites" "$SUITE_OK" || rc_ok=$?
rc_bad=0; run_suite impossible "$WORK/suites-bad" /suites/urban.toml || rc_bad=$?
if docker network ls --format '{{.Name}}' | grep -q "^${PROJECT}_"; then
    log "FAIL: compose created a network: $(docker network ls --format '{{.Name}} {{.Driver}}')"
    exit 1
fi

python3 - "$WORK/suites/urban.toml" "$OUT" "$rc_ok" "$rc_bad" "$BAD_CASE" <<'EOF'
import sys, tomllib
import xml.etree.ElementTree as ET
suite, out, rc_ok, rc_bad, bad = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
cases = tomllib.load(open(suite, "rb"))["case"]
names = {c.get("name", f"{c['scenario']}/{c['setup']}") for c in cases}
problems = []

def junit(label):
    try:
        root = ET.parse(f"{out}/{label}/junit.xml").getroot()
    except (OSError, ET.ParseError) as exc:
        problems.append(f"{label}: no readable JUnit file: {exc}")
        return {}
    result = {}
    for tc in root.iter("testcase"):
        bad_el = tc.find("failure") if tc.find("failure") is not None else tc.find("error")
        result[tc.get("name")] = None if bad_el is None else (bad_el.get("message") or "")
    return result

ok = junit("shipped")
if rc_ok != 0:
    problems.append(f"shipped suite: compose exit {rc_ok}, expected 0")
if ok and not names <= set(ok):
    problems.append(f"shipped suite: JUnit lacks cases {sorted(names - set(ok))}")
failed_ok = {k: v for k, v in ok.items() if v is not None}
if failed_ok:
    problems.append(f"shipped suite: failing cases {failed_ok}")
badres = junit("impossible")
if rc_bad == 0:
    problems.append("impossible expectation: compose exit 0, expected non-zero")
failed_bad = {k: v for k, v in badres.items() if v is not None}
if badres and set(failed_bad) != {bad}:
    problems.append(f"impossible expectation: failing cases {sorted(failed_bad)}, expected [{bad}]")
print(f"shipped suite:    compose exit {rc_ok}, JUnit {len(ok)} testcases, "
      f"{len(failed_ok)} failing")
print(f"impossible case:  compose exit {rc_bad}, JUnit {len(badres)} testcases, failing: "
      + "; ".join(f"{k}: {v}" for k, v in failed_bad.items()))
for p in problems:
    print("FAIL:", p)
sys.exit(1 if problems else 0)
EOF
log "PASS (outputs in $OUT)"
