#!/usr/bin/env bash
# The container image, end to end, on a Debian 12 machine that reaches no image registry:
#   docker/test.sh [--prebuilt BUILD_DIR]   (the default; BUILD_DIR is build/release)
#       the images take the programs of a release build of this checkout (campos, stripped, with
#       the libraries it needs that the base lacks; the RTSP server of simcam): no compilation in
#       the image, so it checks the Dockerfile's runtime stages and everything below in minutes.
#       scripts/test --all runs this, on the binary its release stage built and tested.
#   docker/test.sh --from-source
#       the Dockerfile's own multi-stage build: the -dev packages and the compilation in the
#       image, as an operator's `docker build` runs it. When it passes it records what it read
#       (docker/source-build-stamp --write): scripts/test --all runs it again whenever one of
#       those files differs from the record, so a change to docker/ or scripts/setup is built
#       from source once, and the record is committed with it.
# Either way:
#   1. a local base image: debootstrap of bookworm (minbase) from Debian's mirror, podman import;
#   2. podman build (runtime runc, explicit ulimits, --network host) of docker/Dockerfile's
#      service image and its simcam target, with both base images set to the local one;
#   3. the service with a named volume and a token: its HEALTHCHECK passes, it runs as a user
#      that is not root, a sim:// camera is registered over REST and calibrated, and positions
#      arrive on the WebSocket;
#   4. SIGTERM stops it with exit code 0 after flushing the tracks; restarted on the same volume
#      it still has the camera, its calibration and every stored point, and streams again;
#   5. `docker compose --profile demo up` (Debian's docker-compose on podman's Docker API): the
#      simulated RTSP camera registers itself, and positions it sees arrive on the WebSocket;
# and first, compose.yaml is checked with Debian's docker-compose (`config`, both profiles).
# Run as root (rootful podman). Installs podman, runc, debootstrap, docker-compose and the dnsname
# CNI plugin (service names in compose networks) when missing.
# Environment: DEBIAN_MIRROR (default http://deb.debian.org/debian), CAMPOS_TEST_PORT (18080),
# CAMPOS_BUILD_CA (the CA bundle the build's npm trusts; /etc/ssl/certs/ca-certificates.crt).
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
mode=prebuilt
prebuilt_dir="$repo/build/release"
while [ $# -gt 0 ]; do
  case "$1" in
    --from-source) mode=source; shift ;;
    --prebuilt) mode=prebuilt; prebuilt_dir="$(cd "${2:?--prebuilt needs a build folder}" && pwd)"; shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "docker/test.sh: unknown argument '$1' (see docker/test.sh --help)" >&2; exit 2 ;;
  esac
done
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
port="${CAMPOS_TEST_PORT:-18080}"
work="$repo/build/docker-test"
base=localhost/campos-base:bookworm
image=localhost/campos:test
simcam=localhost/campos-simcam:test
token="docker-test-token"
name=campos-test
started=$(date +%s)

step() { printf '\n--- docker/test.sh: %s (%d s) ---\n' "$*" "$(( $(date +%s) - started ))"; }
fail() {
  echo "docker/test.sh: FAILED: $*" >&2
  for c in campos-test campos-test_campos_1 campos-test_simcam_1; do
    if podman container exists "$c" 2> /dev/null; then
      echo "--- log of $c ---" >&2
      podman logs --tail 40 "$c" >&2 || true
    fi
  done
  exit 1
}
cleanup() {
  local c
  for c in "$name" campos-test_campos_1 campos-test_simcam_1; do
    podman rm -f "$c" > /dev/null 2>&1 || true
  done
  podman volume rm -f campos-test-data campos-test_campos-data > /dev/null 2>&1 || true
  podman network rm -f campos-test_default > /dev/null 2>&1 || true
  [ -z "${podman_service:-}" ] || kill "$podman_service" 2> /dev/null || true
}
trap cleanup EXIT

[ "$(id -u)" -eq 0 ] || fail "run as root (rootful podman)"
need=()
for p in podman runc debootstrap curl docker-compose golang-github-containernetworking-plugin-dnsname; do
  dpkg-query -W -f='${Status}' "$p" 2> /dev/null | grep -q 'install ok installed' || need+=("$p")
done
command -v node > /dev/null || need+=(nodejs)
if [ ${#need[@]} -gt 0 ]; then
  DEBIAN_FRONTEND=noninteractive apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${need[@]}"
fi

# crun fails on this machine kind's cgroups, and podman's default ulimits cannot be applied.
mkdir -p "$work"
cat > "$work/containers.conf" << 'CONF'
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]
[engine]
runtime = "runc"
CONF
export CONTAINERS_CONF="$work/containers.conf"
cleanup

step "compose file: docker-compose config, with and without the demo profile"
# docker-compose 1.29 lists every service whatever the profile: check the profiles it read.
config="$(docker-compose -p campos -f docker/compose.yaml --profile demo config)" ||
  fail "docker-compose config"
services="$(docker-compose -p campos -f docker/compose.yaml config --services | sort | tr '\n' ' ')"
[ "$services" = "campos simcam " ] || fail "compose services: '$services'"
[ "$(grep -c '^    profiles:' <<< "$config")" = 1 ] &&
  grep -A1 '^    profiles:' <<< "$config" | grep -q -- '- demo' ||
  fail "compose: simcam alone should be in the demo profile"
echo "valid; services: $services"

step "base image $base"
if podman image exists "$base"; then
  echo "kept from an earlier run"
else
  rm -rf "$work/rootfs"
  debootstrap --variant=minbase bookworm "$work/rootfs" "$mirror" > "$work/debootstrap.log" 2>&1 ||
    { tail -20 "$work/debootstrap.log"; fail "debootstrap from $mirror"; }
  # Debian's images clean the apt lists and caches the same way.
  rm -rf "$work/rootfs/var/cache/apt/archives/"*.deb "$work/rootfs/var/lib/apt/lists/"*
  tar -C "$work/rootfs" -c . | podman import --message "debootstrap --variant=minbase bookworm" - "$base"
  rm -rf "$work/rootfs"
fi

prebuilt="$repo/build/docker-prebuilt"
if [ "$mode" = prebuilt ]; then
  step "the programs of $prebuilt_dir for the image ($prebuilt)"
  # The libraries are copied from this machine into an image on Debian 12: the same release.
  codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-}")"
  [ "$codename" = bookworm ] ||
    fail "the prebuilt image needs a Debian 12 (bookworm) machine, as its base is; this is '$codename': use --from-source"
  for program in campos tests/rtsp_server; do
    [ -x "$prebuilt_dir/$program" ] ||
      fail "no $prebuilt_dir/$program: build it first (scripts/build release campos_tests), or use --from-source"
  done
  rm -rf "$prebuilt"
  mkdir -p "$prebuilt/out/usr/local/bin" "$prebuilt/simcam"
  strip --strip-unneeded -o "$prebuilt/out/usr/local/bin/campos" "$prebuilt_dir/campos"
  strip --strip-unneeded -o "$prebuilt/simcam/campos-rtsp-server" "$prebuilt_dir/tests/rtsp_server"
  podman run --rm "$base" ldconfig -p > "$work/base-sonames.txt" || fail "ldconfig -p in $base"
  docker/runtime-libs "$prebuilt/out/usr/local/bin/campos" "$work/base-sonames.txt" "$prebuilt/out"
  # The detector model, as scripts/setup installed it on this machine.
  models="${CAMPOS_MODEL_DIR:-/usr/local/share/campos/models}"
  [ -f "$models/nanodet-g.onnx" ] || fail "no detector model in $models: run scripts/setup"
  mkdir -p "$prebuilt/out/usr/local/share/campos/models"
  cp "$models"/* "$prebuilt/out/usr/local/share/campos/models/"
  "$prebuilt/out/usr/local/bin/campos" --version
else
  # Not part of this build's context.
  rm -rf "$prebuilt"
fi

step "podman build $image and $simcam ($mode)"
version="$(sed -n 's/^project(campos VERSION \([0-9.]*\).*/\1/p' CMakeLists.txt)"
revision="$(git rev-parse HEAD 2> /dev/null || echo unknown)"
build_args=(--format docker --network host -f docker/Dockerfile
  --build-arg "BUILD_IMAGE=$base" --build-arg "RUNTIME_IMAGE=$base"
  --build-arg "BINARIES=$([ "$mode" = prebuilt ] && echo prebuilt || echo build)"
  --build-arg "VERSION=$version" --build-arg "REVISION=$revision"
  --build-arg "SOURCE=$(git remote get-url origin 2> /dev/null || echo local)")
# npm reaches its registry from the build; this machine's CA bundle covers a TLS-intercepting proxy.
ca="${CAMPOS_BUILD_CA:-/etc/ssl/certs/ca-certificates.crt}"
[ ! -f "$ca" ] || build_args+=(--secret "id=extra-ca,src=$ca")
podman build "${build_args[@]}" -t "$image" . || fail "podman build of the service"
podman build "${build_args[@]}" --target simcam -t "$simcam" . || fail "podman build of simcam"
size_mb=$(( $(podman image inspect --format '{{.Size}}' "$image") / 1000000 ))
simcam_mb=$(( $(podman image inspect --format '{{.Size}}' "$simcam") / 1000000 ))
base_mb=$(( $(podman image inspect --format '{{.Size}}' "$base") / 1000000 ))
echo "image sizes: $image ${size_mb} MB, $simcam ${simcam_mb} MB, the base ${base_mb} MB"
label="$(podman image inspect --format '{{index .Labels "org.opencontainers.image.version"}}' "$image")"
[ "$label" = "$version" ] || fail "image label version '$label', expected '$version'"
label="$(podman image inspect --format '{{index .Labels "org.opencontainers.image.base.name"}}' "$image")"
[ "$label" = "$base" ] || fail "image label base.name '$label', expected '$base'"
podman run --rm "$image" --version | grep -q "campos $version" || fail "campos --version"

api() { curl -sS -o "$work/body" -w '%{http_code}' "$@"; }
wait_healthy() {  # CONTAINER: podman's timed checks need systemd, so run the image's check here
  local i
  for i in $(seq 1 60); do
    if podman healthcheck run "$1" > /dev/null 2>&1; then
      echo "$1: healthy after $i checks"
      return 0
    fi
    [ "$(podman inspect --format '{{.State.Running}}' "$1")" = true ] || fail "$1 exited"
    sleep 1
  done
  fail "$1 not healthy in 60 s"
}
run_service() {
  podman run -d --name "$name" -p "127.0.0.1:$port:8080" -v campos-test-data:/data \
    -e CAMPOS_API_TOKEN="$token" -e CAMPOS_WORKERS=2 "$image" > /dev/null ||
    fail "podman run $image"
  wait_healthy "$name"
}
points_stored() {  # the sum of point_count over every stored track, page by page
  node -e 'const base=process.argv[1];(async()=>{let n=0,cursor="";for(;;){
    const r=await fetch(base+"/api/v1/tracks?limit=500"+(cursor?"&cursor="+cursor:""),
      {headers:{Authorization:"Bearer "+process.argv[2]}});
    if(!r.ok)throw new Error("GET tracks: "+r.status);const j=await r.json();
    for(const t of j.tracks)n+=t.point_count;if(!j.next_cursor)break;cursor=j.next_cursor}
    console.log(n)})().catch(e=>{console.error(e.message);process.exit(1)})' "http://127.0.0.1:$port" "$token"
}

step "the service on 127.0.0.1:$port, volume campos-test-data"
run_service
[ "$(podman exec "$name" id -u)" != 0 ] || fail "the service runs as root"
[ "$(podman exec "$name" id -un)" = campos ] || fail "the service's user is not campos"
url="http://127.0.0.1:$port"
curl -fsS "$url/" | grep -q 'src="/assets/' || fail "/ does not serve the dashboard"
code=$(api -X POST -H 'Content-Type: application/json' \
  --data '{"name":"yard","url":"sim://demo?camera=cam1"}' "$url/api/v1/cameras")
[ "$code" = 401 ] || fail "POST without the token answered $code, not 401"
code=$(api -X POST -H 'Content-Type: application/json' -H "Authorization: Bearer $token" \
  --data '{"name":"yard","url":"sim://demo?camera=cam1","description":"docker/test.sh"}' \
  "$url/api/v1/cameras")
[ "$code" = 201 ] || fail "POST camera answered $code: $(cat "$work/body")"
camera_id=$(node -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1])).id)' "$work/body")
# The demo scene's exact calibration of cam1, from `campos simulate` in the image itself (the
# demo's scene: 4 cameras of 768x576; one frame is enough).
podman exec "$name" campos simulate --out /tmp/scene --cameras 4 --size 768x576 --seconds 0.1 \
  > /dev/null 2>&1 || fail "campos simulate in the container"
podman exec "$name" cat /tmp/scene/site.json |
  node -e 'let s="";process.stdin.on("data",d=>s+=d).on("end",()=>console.log(JSON.stringify(JSON.parse(s).cameras[0].calibration)))' \
  > "$work/calibration.json"
code=$(api -X PUT -H 'Content-Type: application/json' -H "Authorization: Bearer $token" \
  --data-binary @"$work/calibration.json" "$url/api/v1/cameras/$camera_id/calibration")
[ "$code" = 201 ] || [ "$code" = 200 ] || fail "PUT calibration answered $code: $(cat "$work/body")"
echo "camera $camera_id registered and calibrated"
node docker/ws-positions.mjs "ws://127.0.0.1:$port/api/v1/stream" 10 1 > /dev/null &&
  fail "the stream opened without the token"
node docker/ws-positions.mjs "ws://127.0.0.1:$port/api/v1/stream?token=$token" 120 10 ||
  fail "no positions on the WebSocket"

step "SIGTERM, then a restart on the same volume"
sleep 2
before=$(points_stored)
[ "$before" -gt 0 ] || fail "no track points stored before the stop"
podman stop --time 30 "$name" > /dev/null
exit_code=$(podman inspect --format '{{.State.ExitCode}}' "$name")
logs="$(podman logs "$name" 2>&1)"
! grep -q -- "$token" <<< "$logs" || fail "the token appears in the log"
[ "$exit_code" = 0 ] || fail "the service exited with $exit_code on SIGTERM"
grep -q '"signal":"SIGTERM"' <<< "$logs" || fail "the log names no SIGTERM"
grep -q '"msg":"tracks_flushed"\|tracks_flushed' <<< "$logs" || fail "the log has no tracks_flushed"
echo "stopped with exit code 0; $(grep -o '"points_written":[0-9]*' <<< "$logs" | tail -1)"
podman rm "$name" > /dev/null
run_service
code=$(api -H "Authorization: Bearer $token" "$url/api/v1/cameras/$camera_id")
[ "$code" = 200 ] || fail "after the restart GET camera $camera_id answered $code"
code=$(api -H "Authorization: Bearer $token" "$url/api/v1/cameras/$camera_id/calibration")
[ "$code" = 200 ] || fail "after the restart the camera has no calibration ($code)"
after=$(points_stored)
echo "track points stored: $before before the stop, $after after the restart"
[ "$after" -ge "$before" ] || fail "points were lost: $before before the stop, $after after"
node docker/ws-positions.mjs "ws://127.0.0.1:$port/api/v1/stream?token=$token" 120 5 ||
  fail "no positions on the WebSocket after the restart"
! podman logs "$name" 2>&1 | grep -q -- "$token" || fail "the token appears in the log"
podman stop --time 30 "$name" > /dev/null
podman rm "$name" > /dev/null

step "docker compose --profile demo up: the service and its simulated RTSP camera"
# Debian's docker-compose against podman's Docker-compatible API, so that compose.yaml itself,
# its volume, its health-gated start and its service names (dnsname) are what is tested.
podman system service --time=0 "unix://$work/podman.sock" > "$work/podman-service.log" 2>&1 &
podman_service=$!
for i in $(seq 1 50); do [ -S "$work/podman.sock" ] && break; sleep 0.2; done
compose=(env DOCKER_HOST="unix://$work/podman.sock" CAMPOS_PORT="$port" CAMPOS_IMAGE="$image"
  CAMPOS_SIMCAM_IMAGE="$simcam" docker-compose -p campos-test -f docker/compose.yaml --profile demo)
"${compose[@]}" up -d --no-build > "$work/compose-up.log" 2>&1 &
compose_up=$!
# compose waits for the service to be healthy; podman's timed checks need systemd: run them.
for i in $(seq 1 90); do
  podman container exists campos-test_campos_1 && podman healthcheck run campos-test_campos_1 \
    > /dev/null 2>&1 && break
  [ "$i" -lt 90 ] || { cat "$work/compose-up.log"; fail "the compose service never turned healthy"; }
  sleep 1
done
wait "$compose_up" || { cat "$work/compose-up.log"; fail "docker-compose up"; }
for i in $(seq 1 90); do
  podman logs campos-test_simcam_1 2>&1 | grep -q "registered with campos" && break
  [ "$i" -lt 90 ] || fail "simcam did not register in 90 s"
  sleep 1
done
sim_id=$(curl -fsS "$url/api/v1/cameras" | node -e 'let s="";process.stdin.on("data",d=>s+=d).on("end",
  ()=>console.log(JSON.parse(s).cameras.find(c=>c.url==="rtsp://simcam:8554/cam").id))')
echo "simcam registered as camera $sim_id"
node docker/ws-positions.mjs "ws://127.0.0.1:$port/api/v1/stream" 120 10 "$sim_id" ||
  fail "no positions from the RTSP camera on the WebSocket"
"${compose[@]}" down -v > /dev/null 2>&1 || fail "docker-compose down"

if [ "$mode" = source ]; then
  docker/source-build-stamp --write
fi
step "passed ($mode): image ${size_mb} MB (simcam ${simcam_mb} MB); $(( $(date +%s) - started )) s in all"
