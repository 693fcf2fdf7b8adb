#!/usr/bin/env bash
# The uvdar-rx package under real systemd: boots a Debian 12 container with
# `systemd-nspawn --boot`, installs the .deb files built from BUILD_DIR with apt (so the
# dependencies dpkg-shlibdeps named resolve from Debian's mirror), then checks that
#   - the package created the uvdar user and the gpio group, and marked the config a conffile;
#   - the service reaches active (Type=notify: only through READY=1) with the shipped config
#     (fake camera), SCHED_FIFO allowed through the sandbox, and decodes IDs for a client;
#   - STATUS= shows in `systemctl status`;
#   - the daemon's log lines reach journald (journalctl -u uvdar-rx);
#   - a frozen detector thread (test hook UVDAR_TEST_FREEZE_DETECTOR_AFTER_S) stops the
#     watchdog pings and systemd restarts the service;
#   - a config error (exit 2) is not restarted (RestartPreventExitStatus=2).
# The container is always shut down at the end (trap). Each phase's time is printed.
#
#   boot_test.sh BUILD_DIR
# Needs root, systemd-nspawn (systemd-container), debootstrap and dpkg-dev (cpack's
# dpkg-shlibdeps); without them it prints why and exits 77 (CTest: skipped).
# The debootstrap tree and apt's downloads are cached in $UVDAR_BOOT_TEST_CACHE
# (default /var/cache/uvdar-rx-boot-test): the first run takes ~3 min more.
set -euo pipefail

build=$(cd "${1:?usage: boot_test.sh BUILD_DIR}" && pwd)
cache=${UVDAR_BOOT_TEST_CACHE:-/var/cache/uvdar-rx-boot-test}
machine=uvdar-boot-$$

skip() { echo "SKIPPED: $*"; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "the systemd boot test needs root (systemd-nspawn)"
for tool in systemd-nspawn debootstrap nsenter flock pgrep cpack dpkg-shlibdeps; do
  command -v "$tool" >/dev/null || skip "$tool not found (apt-get install systemd-container debootstrap dpkg-dev)"
done

t0=$(date +%s)
phase_start=$t0
phase() {  # prints how long the previous phase took
  local now; now=$(date +%s)
  echo "== [$((now - t0)) s, previous phase $((now - phase_start)) s] $*"
  phase_start=$now
}
fail() { echo "FAIL: $*" >&2; exit 1; }

# --- packages ---------------------------------------------------------------------------
phase "building the packages (cpack) from $build"
pkgdir=$(mktemp -d)
nspawn_pid=
leader=
cleanup() {
  local rc=$?
  if [[ -n $nspawn_pid ]] && kill -0 "$nspawn_pid" 2>/dev/null; then
    echo "== shutting the container down"
    local down_start; down_start=$(date +%s)
    # nspawn asks the container's systemd to halt, then deletes the ephemeral copy of the tree
    # (with the installed packages, a loaded machine takes a while).
    kill -TERM "$nspawn_pid" 2>/dev/null || true
    local halted=
    for _ in $(seq 1800); do
      [[ -z $halted && -n $leader ]] && ! kill -0 "$leader" 2>/dev/null && halted=$(( $(date +%s) - down_start ))
      kill -0 "$nspawn_pid" 2>/dev/null || break
      sleep 0.1
    done
    [[ -n $halted ]] && echo "container halted in $halted s"
    if kill -0 "$nspawn_pid" 2>/dev/null; then
      echo "systemd-nspawn still there after 180 s: killed" >&2
      tail -n 20 "$pkgdir/nspawn.log" >&2 || true
      kill -KILL "$nspawn_pid" 2>/dev/null || true
    fi
    wait "$nspawn_pid" 2>/dev/null || true
    echo "container down in $(( $(date +%s) - down_start )) s"
    # Our ephemeral copy, if nspawn was killed before it could delete it (other runs' copies
    # in the cache are left alone).
    local copy
    copy=$(sed -n 's/^Spawning container .* on \(.*\)\.$/\1/p' "$pkgdir/nspawn.log" | head -n 1)
    if [[ -n $copy && -d $copy && $copy == "$cache"/.#machine.* ]]; then
      rm -rf "$copy" "$cache/.#$(basename "$copy").lck"
    fi
  fi
  rm -rf "$pkgdir"
  echo "== total $(( $(date +%s) - t0 )) s"
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM
(cd "$build" && cpack -G DEB -B "$pkgdir" >"$pkgdir/cpack.log" 2>&1) || { cat "$pkgdir/cpack.log"; fail "cpack failed"; }
daemon_deb=$(ls "$pkgdir"/uvdar-rx_*.deb) || fail "cpack made no uvdar-rx_*.deb"
dev_deb=$(ls "$pkgdir"/uvdar-rx-dev_*.deb) || fail "cpack made no uvdar-rx-dev_*.deb"
echo "$(basename "$daemon_deb"): Depends: $(dpkg-deb -f "$daemon_deb" Depends)"
echo "$(basename "$dev_deb")"

# --- Debian 12 tree (cached) --------------------------------------------------------------
mirror=${UVDAR_DEBIAN_MIRROR:-}
if [[ -z $mirror ]]; then
  # The machine's own Debian mirror (deb822 or one-line sources), else Debian's.
  mirror=$(cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '/^URIs:/ && $2 ~ /\/debian\/?$/ {print $2; exit}')
  [[ -n $mirror ]] || mirror=$(awk '$1 == "deb" && $2 ~ /\/debian\/?$/ {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)
  [[ -n $mirror ]] || mirror=http://deb.debian.org/debian
fi
mkdir -p "$cache/apt-archives/partial" "$cache/apt-lists/partial"
# One run at a time per cache (the tree, apt's lists and downloads are shared).
exec 9>"$cache/run.lock"
flock -w 1200 9 || fail "another boot test has held $cache/run.lock for 20 minutes"
if [[ ! -x $cache/rootfs/usr/lib/systemd/systemd ]]; then
  phase "debootstrap bookworm from $mirror into $cache/rootfs (cached for the next runs)"
  rm -rf "$cache/rootfs.partial"
  debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus,udev bookworm "$cache/rootfs.partial" "$mirror" \
    >"$cache/debootstrap.log" 2>&1 || { tail -n 30 "$cache/debootstrap.log"; fail "debootstrap failed"; }
  mv "$cache/rootfs.partial" "$cache/rootfs"
fi

# --- boot ---------------------------------------------------------------------------------
phase "booting $machine (systemd-nspawn --boot --ephemeral)"
nspawn_args=(--directory="$cache/rootfs" --ephemeral --boot --machine="$machine" --console=passive
  --bind-ro="$pkgdir":/uvdar-pkgs
  --bind="$cache/apt-archives":/var/cache/apt/archives --bind="$cache/apt-lists":/var/lib/apt/lists)
# Without systemd as the host's init (a CI container) there is no machined to register with
# and no manager to create a scope: the container stays in nspawn's own cgroup.
[[ -d /run/systemd/system ]] || nspawn_args+=(--register=no --keep-unit)
systemd-nspawn "${nspawn_args[@]}" >"$pkgdir/nspawn.log" 2>&1 &
nspawn_pid=$!
# The container's init: nspawn's child that runs systemd in a PID namespace of its own (before
# that, the child is still nspawn copying the tree or setting up).
container_init() {
  local c
  for c in $(pgrep -P "$nspawn_pid"); do
    [[ $(readlink "/proc/$c/ns/pid" 2>/dev/null) != "$(readlink /proc/self/ns/pid)" &&
       $(cat "/proc/$c/comm" 2>/dev/null) == systemd ]] && { echo "$c"; return 0; }
  done
  return 1
}
leader=
for _ in $(seq 600); do
  leader=$(container_init) && break
  kill -0 "$nspawn_pid" 2>/dev/null || { cat "$pkgdir/nspawn.log"; fail "systemd-nspawn exited"; }
  sleep 0.1
done
[[ -n $leader ]] || { cat "$pkgdir/nspawn.log"; fail "no systemd in the container after 60 s"; }
# Commands run inside the container by entering its init's namespaces: works with or without
# machined on the host (systemctl -M and machinectl need it; a CI container has none).
ct() { nsenter --target "$leader" --all -- /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 "$@"; }
# systemctl needs the manager's socket, which exists a moment after init starts.
for _ in $(seq 600); do ct test -S /run/systemd/private && break; sleep 0.1; done
state=$(ct timeout 120 systemctl is-system-running --wait || true)
echo "container systemd: $state"
case $state in
  running|degraded) ;;
  *) cat "$pkgdir/nspawn.log"; fail "the container did not finish booting ($state)" ;;
esac
[[ $state == degraded ]] && ct systemctl --failed --no-pager || true

# --- install --------------------------------------------------------------------------------
phase "apt-get install the two packages (dependencies from $mirror)"
ct apt-get update -q >"$pkgdir/apt.log" 2>&1 || { cat "$pkgdir/apt.log"; fail "apt-get update failed in the container"; }
ct env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends -o Dpkg::Options::=--force-unsafe-io \
  "/uvdar-pkgs/$(basename "$daemon_deb")" "/uvdar-pkgs/$(basename "$dev_deb")" >>"$pkgdir/apt.log" 2>&1 ||
  { tail -n 40 "$pkgdir/apt.log"; fail "apt-get install of the packages failed"; }
grep -E "^(Setting up|Processing triggers for) uvdar" "$pkgdir/apt.log" || true
ct getent passwd uvdar >/dev/null || fail "the package did not create the user uvdar"
ct getent group gpio >/dev/null || fail "the package did not create the group gpio (the unit and rules name it)"
grep -q "/etc/uvdar-rx/uvdar-rx.toml" <<<"$(ct dpkg-query -W -f='${Conffiles}\n' uvdar-rx)" ||
  fail "/etc/uvdar-rx/uvdar-rx.toml is not a conffile of uvdar-rx"
ct sh -c 'ls /usr/lib/*/cmake/uvdar/uvdarConfig.cmake /usr/lib/*/pkgconfig/uvdar.pc /usr/include/uvdar/protocol/client.hpp' ||
  fail "uvdar-rx-dev installed no uvdarConfig.cmake"
ct systemctl cat uvdar-rx.service >/dev/null || fail "systemd does not know uvdar-rx.service after the install"

# The shipped config, on a free port (the host's network is shared) and with SCHED_FIFO, so
# that the real-time path is tried through the sandbox (CAP_SYS_NICE, @resources).
port=$((20000 + RANDOM % 30000))
ct cp /etc/uvdar-rx/uvdar-rx.toml /root/uvdar-rx.toml.orig
ct sed -i -E "s/^port = [0-9]+/port = $port/; s/^realtime_priority = 0/realtime_priority = 10/" /etc/uvdar-rx/uvdar-rx.toml
ct grep -q "^port = $port" /etc/uvdar-rx/uvdar-rx.toml && ct grep -q "^realtime_priority = 10" /etc/uvdar-rx/uvdar-rx.toml ||
  fail "the shipped config has no 'port = ' or 'realtime_priority = 0' line for the test to change"
show() { ct systemctl show -P "$1" uvdar-rx.service; }
# Waits up to $1 s for `$2...` to succeed.
wait_until() {
  local deadline=$(( $(date +%s) + $1 )); shift
  until "$@"; do
    (( $(date +%s) < deadline )) || return 1
    sleep 0.2
  done
}
journal() { ct journalctl -u uvdar-rx.service --no-pager -o cat "$@"; }
# The journal's position now; `journal --after-cursor=C` shows what came after it.
journal_cursor() { ct journalctl -q -n 1 --show-cursor --no-pager | sed -n 's/^-- cursor: //p'; }

# --- READY, STATUS, journald -----------------------------------------------------------------
phase "start: READY=1, STATUS=, journald, a client decodes IDs"
# Type=notify: `systemctl start` returns once READY=1 arrived (or fails).
ct systemctl start uvdar-rx.service || { ct systemctl status uvdar-rx --no-pager || true; journal || true; fail "uvdar-rx did not start"; }
[[ $(show ActiveState) == active ]] || fail "uvdar-rx is $(show ActiveState) after start"
[[ $(show Type) == notify ]] || fail "the unit is not Type=notify"
# (grep reads a captured text: with pipefail, `cmd | grep -q` fails when cmd gets SIGPIPE.)
status_has_text() { grep -q 'Status: "cam0 streaming' <<<"$(ct systemctl status uvdar-rx.service --no-pager)"; }
wait_until 20 status_has_text || { ct systemctl status uvdar-rx --no-pager || true; fail "systemctl status shows no STATUS= line from the daemon"; }
ct systemctl status uvdar-rx.service --no-pager | grep 'Status:'
journal_has() { grep -q -- "$1" <<<"$(journal)"; }
wait_until 20 journal_has "starting with /etc/uvdar-rx/uvdar-rx.toml" || fail "the daemon's start line is not in the journal"
wait_until 20 journal_has "ready" || fail "the daemon's 'ready' line is not in the journal"
grep -E "starting with|serving protocol|ready" <<<"$(journal)" | head -n 3 || true
if journal_has "SCHED_FIFO"; then journal | grep "SCHED_FIFO"; fail "the sandbox refused SCHED_FIFO"; fi
main_pid=$(show MainPID)
fifo_threads=$(ct sh -c "for s in /proc/$main_pid/task/*/stat; do cut -d')' -f2 \$s | awk '{print \$39}'; done" | grep -c '^1$' || true)
echo "threads with SCHED_FIFO: $fifo_threads"
(( fifo_threads >= 4 )) || fail "expected the capture, detector, tracker and network threads on SCHED_FIFO, found $fifo_threads"
listen=$(ct timeout 30 uvdar-listen --port "$port" --json --count 300 2>&1) || { echo "$listen" | tail -n 5; fail "uvdar-listen got no reports"; }
grep -q '"id":[0-9]' <<<"$listen" || { echo "$listen" | head -c 3000; fail "the client saw no decoded ID in 300 reports"; }
echo "uvdar-listen: $(grep -c '"id":[0-9]' <<<"$listen") of 300 reports carry a decoded ID"

# --- watchdog ---------------------------------------------------------------------------------
phase "watchdog: a frozen detector thread gets the service restarted"
cursor=$(journal_cursor)
ct mkdir -p /run/systemd/system/uvdar-rx.service.d
ct sh -c 'printf "[Service]\nEnvironment=UVDAR_TEST_FREEZE_DETECTOR_AFTER_S=2\n" > /run/systemd/system/uvdar-rx.service.d/freeze.conf'
ct systemctl daemon-reload
ct systemctl restart uvdar-rx.service
frozen_start=$(date +%s)
# (NRestarts is not used: a manual restart may reset it.)
restarted() { grep -q "Scheduled restart job" <<<"$(journal --after-cursor="$cursor")"; }
wait_until 60 restarted || { journal -n 30 || true; fail "no restart within 60 s of freezing the detector"; }
echo "restarted $(( $(date +%s) - frozen_start )) s after the restart with the hook (freeze at 2 s, WatchdogSec=5s)"
grep -q "Watchdog timeout" <<<"$(journal --after-cursor="$cursor")" ||
  fail "the restart was not the watchdog's (no 'Watchdog timeout' in the journal)"
journal --after-cursor="$cursor" | grep -E "Watchdog timeout|Scheduled restart" | tail -n 2
ct rm /run/systemd/system/uvdar-rx.service.d/freeze.conf
ct systemctl daemon-reload
# A frozen instance cannot finish a SIGTERM (it joins the frozen thread): kill it outright.
ct systemctl kill --signal=SIGKILL uvdar-rx.service || true
ct systemctl restart uvdar-rx.service
[[ $(show ActiveState) == active ]] || fail "uvdar-rx did not come back after the hook was removed"

# --- config error ---------------------------------------------------------------------------
phase "config error: exit 2, not restarted"
cursor=$(journal_cursor)
ct sh -c 'printf "[daemon]\nlog_level = \"loud\"\n" > /etc/uvdar-rx/uvdar-rx.toml'
if ct systemctl restart uvdar-rx.service; then fail "uvdar-rx started with a bad config"; fi
# Restart=on-failure alone would put it in auto-restart (activating) and start it again after
# RestartSec; failed means systemd gave up on it at once.
is_failed() { [[ $(show ActiveState) == failed ]]; }
wait_until 30 is_failed || fail "uvdar-rx is $(show ActiveState)/$(show SubState), not failed, after a config error"
[[ $(show ExecMainStatus) == 2 ]] || fail "the daemon exited $(show ExecMainStatus) on a config error, not 2"
[[ $(show Result) == exit-code ]] || fail "Result=$(show Result), expected exit-code"
after=$(journal --after-cursor="$cursor")
if grep -q "Scheduled restart job" <<<"$after"; then echo "$after"; fail "a config error was restarted"; fi
grep -q "uvdar-rx.toml:2" <<<"$after" || { echo "$after"; fail "the config error in the journal does not name the file and line"; }
grep "uvdar-rx.toml:2" <<<"$after" | tail -n 1
echo "failed with status 2, Result=exit-code, no restart"
ct cp /root/uvdar-rx.toml.orig /etc/uvdar-rx/uvdar-rx.toml

phase "all checks passed"
