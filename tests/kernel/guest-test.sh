#!/bin/bash
# SPDX-License-Identifier: MIT
# Inside the real-kernel test VM (root, systemd as PID 1): loads i2c-dev, i2c-stub and gpio-sim,
# installs the acceld package, plays the ADXL345 through the stub's registers and INT1 through a
# gpio-sim line (sensor_player, at the rate plan acceld reports), and checks the daemon, and the MQTT
# bridge against a mosquitto on the loopback, as a user would meet them. Prints TAP-style "ok"/"not ok"
# lines.
set -u
export PATH=/usr/sbin:/usr/bin:/sbin:/bin
number=0
ok() {
    number=$((number + 1))
    echo "ok $number - $*"
}
failures=0
not_ok() {
    number=$((number + 1))
    failures=$((failures + 1))
    echo "not ok $number - $*"
}
note() { echo "# $*"; }
# check DESCRIPTION COMMAND...: ok when the command succeeds; its output is shown when it fails.
check() {
    local description=$1
    shift
    if "$@" >/tmp/check.out 2>&1; then
        ok "$description"
    else
        not_ok "$description"
        head -n 15 /tmp/check.out | sed 's/^/#   /'
    fi
}
# wait_for SECONDS COMMAND...: retries the command every 0.2 s.
wait_for() {
    local deadline=$(($(date +%s) + $1))
    shift
    until "$@" >/dev/null 2>&1; do
        [ "$(date +%s)" -ge "$deadline" ] && return 1
        sleep 0.2
    done
}
# wait_for_output SECONDS COMMAND...: like wait_for, showing the last try's output.
wait_for_output() {
    local deadline=$(($(date +%s) + $1))
    shift
    until "$@" >/tmp/wait.out 2>&1; do
        if [ "$(date +%s)" -ge "$deadline" ]; then
            cat /tmp/wait.out
            return 1
        fi
        sleep 0.5
    done
    cat /tmp/wait.out
}
elapsed() { echo $(($(date +%s) - t0)); }
t0=$(date +%s)
note "kernel $(uname -r), up $(cut -d' ' -f1 /proc/uptime) s"

# --- The kernel side. ---
check "modprobe i2c-dev" modprobe i2c-dev
check "modprobe i2c-stub chip_addr=0x53" modprobe i2c-stub chip_addr=0x53
check "modprobe gpio-sim (out of tree, with irq_sim)" modprobe gpio-sim

bus_number=""
for adapter in /sys/bus/i2c/devices/i2c-*; do
    [ "$(cat "$adapter/name" 2>/dev/null)" = "SMBus stub driver" ] && bus_number=${adapter##*-}
done
bus=/dev/i2c-$bus_number
check "the stub is an I2C adapter with a device node ($bus)" test -n "$bus_number" -a -c "$bus"

# Registers of the ADXL345 (datasheet): the harness plays the sensor in the stub's register file.
DEVID=0x00
INT_SOURCE=0x30
DATAX0=0x32
FIFO_STATUS=0x39
reg_set() { i2cset -y "$bus_number" 0x53 "$1" "$2"; }
reg_get() { i2cget -y "$bus_number" 0x53 "$1"; }
reg_set $DEVID 0xe5
check "the stub answers SMBus byte reads: DEVID = 0xe5" test "$(reg_get $DEVID)" = 0xe5
check "the stub refuses plain I2C reads (EOPNOTSUPP), as the test expects" \
    bash -c "! i2ctransfer -y $bus_number r1@0x53"

# gpio-sim through configfs: one bank of 4 lines, line 0 named after the INT1 wire.
sim=/sys/kernel/config/gpio-sim/acceld
gpio_chip=""
gpio_pull=""
make_gpio_sim() {
    mountpoint -q /sys/kernel/config || mount -t configfs none /sys/kernel/config
    mkdir -p "$sim/bank0/line0" &&
        echo 4 >"$sim/bank0/num_lines" &&
        echo acceld-test-int >"$sim/bank0/label" &&
        echo ADXL345_INT1 >"$sim/bank0/line0/name" &&
        echo 1 >"$sim/live" || return 1
    gpio_chip=$(cat "$sim/bank0/chip_name")
    gpio_pull=/sys/bus/platform/devices/$(cat "$sim/dev_name")/$gpio_chip/sim_gpio0/pull
    test -c "/dev/$gpio_chip" -a -w "$gpio_pull"
}
check "gpio-sim chip made live through configfs" make_gpio_sim
note "gpio-sim chip /dev/$gpio_chip, pull file $gpio_pull"
set_int1() { echo "pull-$1" >"$gpio_pull"; }
gpio_edge_seen() {
    local events=/tmp/gpiomon.out
    gpiomon --num-events=1 --rising-edge "$gpio_chip" 0 >"$events" 2>&1 &
    local monitor=$!
    wait_for 10 bash -c "gpioinfo $gpio_chip | grep -q '\"gpiomon\"'" # the line is requested
    set_int1 up
    wait_for 10 grep -q RISING "$events"
    local rc=$?
    kill "$monitor" 2>/dev/null
    wait "$monitor" 2>/dev/null
    set_int1 down
    cat "$events"
    return $rc
}
set_int1 down
check "a rising edge made with the line's pull file reaches a gpiod event request" gpio_edge_seen
note "kernel side ready after $(elapsed) s"

# --- The package. ---
check "dpkg -i acceld.deb" timeout 120 dpkg -i /opt/acceld-test/acceld.deb
udevadm settle
check "the package created the system user acceld" \
    bash -c 'uid=$(id -u acceld) && [ "$uid" -lt 1000 ] && getent group acceld i2c gpio'
owned_by() { # device group:mode
    stat -c '%n %U:%G %a' "$1"
    udevadm info -q property "$1" | grep -E '^(SUBSYSTEM|DEVNAME)='
    [ "$(stat -c %G:%a "$1")" = "$2" ]
}
check "$bus belongs to group i2c, mode 0660" owned_by "$bus" i2c:660
check "/dev/$gpio_chip belongs to group gpio, mode 0660" owned_by "/dev/$gpio_chip" gpio:660
check "acceld.socket is enabled and listening" \
    bash -c 'systemctl is-enabled acceld.socket && systemctl is-active acceld.socket'
check "acceld.service waits for its first client" \
    bash -c '! systemctl is-active acceld.service'
socket=/run/acceld/acceld.sock
check "socket $socket is root:acceld, mode 0660" \
    test "$(stat -c %F:%U:%G:%a "$socket")" = "socket:root:acceld:660"

# For the probe, the sensor at rest, z up: 256 counts per g in full resolution, little endian, and
# FIFO_STATUS and INT_SOURCE as at a watermark. The sensor player takes over once the daemon runs.
set_axes() { # x y z in counts
    local reg=$DATAX0 value
    for value in "$1" "$2" "$3"; do
        value=$(((value + 65536) % 65536))
        reg_set "$reg" $((value & 0xff))
        reg_set $((reg + 1)) $((value >> 8))
        reg=$((reg + 2))
    done
}
set_axes 0 0 256
reg_set $FIFO_STATUS 16
reg_set $INT_SOURCE 0x82 # DATA_READY and Watermark

probe_out=$(timeout 60 accelctl probe --bus "$bus" --address 0x53 --seconds 1 --json 2>&1)
probe_rc=$?
note "accelctl probe (exit $probe_rc): $(head -c 600 <<<"$probe_out")"
check "accelctl probe reads DEVID 0xe5 on $bus" \
    test "$probe_rc:$(jq -r '.devid | ascii_downcase' <<<"$probe_out" 2>/dev/null)" = "0:0xe5"

note "package installed after $(elapsed) s"
check "/etc/acceld/acceld.toml is a conffile of the package" \
    bash -c "dpkg-query -W -f='\${Conffiles}' acceld | grep -q ' /etc/acceld/acceld.toml '"
mkdir -p /etc/acceld
cat >/etc/acceld/acceld.toml <<CONFIG
# Written by the real-kernel test: the stub's bus and the gpio-sim line as INT1.
[daemon]
log_level = "debug"

[sensor]
bus = "$bus"
address = 0x53
rate_hz = 40

[interrupt]
chip = "acceld-test-int"
line = "ADXL345_INT1"
pin = 1
CONFIG

# --- The daemon. ---
status_out=$(timeout 60 accelctl status --json 2>&1)
status_rc=$?

# --- The sensor player: samples paced by acceld's native rate, the FIFO count and an INT1 edge per
# batch, poses taken from a named pipe. It starts as soon as the daemon reports its rate plan (a
# register file that never changes is a stuck sensor, and acceld does not feed the watchdog while
# its data is stuck) and runs to the end, across restarts. ---
player_dir=/run/acceld-test
mkdir -p "$player_dir"
player_control=$player_dir/player.control
player_status=$player_dir/player.status # "samples edges queued late"
mkfifo "$player_control"
plan() { jq -r ".sensor.$1 // empty" <<<"$status_out" 2>/dev/null; }
native_hz=$(plan native_hz)
watermark=$(plan watermark)
averaging=$(plan averaging)
/opt/acceld-test/sensor_player --bus "$bus" --rate "${native_hz:-0}" --watermark "${watermark:-0}" \
    --averaging "${averaging:-1}" --pull "$gpio_pull" --control "$player_control" \
    --status "$player_status" --seed 345 \
    0 0 256 0 >"$player_dir/player.log" 2>&1 &
player_pid=$!
[ $status_rc -eq 0 ] || note "accelctl status: $status_out"
check "a client's connection starts acceld.service (accelctl status exit 0)" test $status_rc -eq 0
check "acceld.service reached READY (active, running)" \
    test "$(systemctl show -P ActiveState,SubState acceld.service | paste -sd,)" = "active,running"
sensor_sees_devid() {
    local out
    out=$(timeout 20 accelctl status --json) || return 1
    jq -c '.sensor | {state, devid, interrupt, last_error}' <<<"$out"
    [ "$(jq -r '.sensor.devid | ascii_downcase' <<<"$out")" = 0xe5 ]
}
check "accelctl status sees the ADXL345 (DEVID 0xe5)" wait_for_output 20 sensor_sees_devid
note "status text: $(systemctl show -P StatusText acceld.service)"

status_field() { timeout 10 accelctl status --json 2>/dev/null | jq -r ".sensor.$1 // empty"; }
sensor_counter() { timeout 10 accelctl status --json 2>/dev/null | jq ".sensor.counters.$1 // -1"; }
waits_on_int1() { # acceld services the FIFO on INT1 edges, not on its fallback timer
    local irq
    irq=$(status_field interrupt)
    echo "interrupt source: '$irq'"
    [[ $irq == "$gpio_chip line 0 (ADXL345_INT1) rising" ]]
}
check "acceld waits on INT1 through the gpio-sim line" wait_for_output 20 waits_on_int1

player_field() { cut -d' ' -f"$1" "$player_status" 2>/dev/null; }
player_plays() { [ "$(player_field 1)" -gt 0 ] 2>/dev/null && kill -0 "$player_pid"; }
check "the sensor player plays at acceld's native rate ($native_hz Hz)" \
    bash -c "$(declare -f wait_for player_field player_plays); player_status=$player_status \
        player_pid=$player_pid wait_for 10 player_plays || { cat $player_dir/player.log; false; }"
note "acceld's plan: $(jq -c '.sensor | {rate_hz, native_hz, averaging, watermark}' <<<"$status_out")"
note "$(head -n1 "$player_dir/player.log")"
per_edge=$(sed -n 's/.*an edge every \([0-9]*\) samples.*/\1/p' "$player_dir/player.log")
# play X Y Z HOLD RAMP: queue a pose (counts, seconds); the player holds the last one until told more.
play() { timeout 5 bash -c "echo '$*' >$player_control"; }

follows_harness() { # x y z: acceld's raw counts come within noise of the pose the player moves to
    play "$1 $2 $3 0 0.3"
    local deadline=$(($(date +%s) + 20)) sample=""
    while [ "$(date +%s)" -lt "$deadline" ]; do
        sample=$(timeout 10 accelctl read --json 2>/dev/null)
        if [ -n "$sample" ] && [ "$(jq --argjson x "$1" --argjson y "$2" --argjson z "$3" \
            '[.raw[0] - $x, .raw[1] - $y, .raw[2] - $z] | map(if . < 0 then -. else . end) | max < 4' \
            <<<"$sample" 2>/dev/null)" = true ]; then
            echo "$sample"
            return 0
        fi
        sleep 0.2
    done
    echo "last sample: $sample"
    return 1
}
stuck_before=$(sensor_counter reinits_by_cause.stuck_data)
check "accelctl read returns the player's z-up pose (0, 0, 256)" follows_harness 0 0 256
check "accelctl read follows the player to x-up (256, 0, 0)" follows_harness 256 0 0
check "accelctl read follows the player to y-down (0, -256, 0)" follows_harness 0 -256 0

# Edges and interrupts over the same few seconds: each reading brackets the other's.
interrupts_follow_edges() {
    local e0 i0 e1 i1 t0_ns t1_ns
    e0=$(player_field 2) t0_ns=$(date +%s%N) i0=$(sensor_counter interrupts)
    sleep 4
    i1=$(sensor_counter interrupts) t1_ns=$(date +%s%N) e1=$(player_field 2)
    local edges=$((e1 - e0)) interrupts=$((i1 - i0)) ms=$(((t1_ns - t0_ns) / 1000000))
    local expected=$((ms * native_hz / ${per_edge:-1} / 1000))
    echo "in $ms ms: $edges player edges (the plan makes $expected), $interrupts acceld interrupts"
    # The status file lags up to 250 ms. A sampler woken late takes two queued edges as one: under
    # TCG on a loaded host (load 3.8 on 2 cores) a quarter of the edges came that way.
    [ "$edges" -ge $((expected * 80 / 100)) ] && [ "$interrupts" -ge $((edges * 60 / 100)) ] &&
        [ "$interrupts" -le $((edges + edges / 10 + 2)) ]
}
check "the interrupt count rises at the rate the player makes INT1 edges" interrupts_follow_edges
note "$(cat /tmp/check.out)"
stuck_after=$(sensor_counter reinits_by_cause.stuck_data)
check "no stuck-data re-initialisation while the player plays ($stuck_before before, $stuck_after after)" \
    test "$stuck_before" -ge 0 -a "$stuck_after" -eq "$stuck_before"
note "counters: $(timeout 10 accelctl status --json 2>/dev/null | jq -c '.sensor.counters')"

note "daemon and player checked after $(elapsed) s"
. /opt/acceld-test/client-library.sh # the C and Python client libraries, from their packages
main_pid() { systemctl show -P MainPID acceld.service; }
restarted() {
    local old=$1
    [ "$(systemctl show -P ActiveState,SubState acceld.service | paste -sd,)" = "active,running" ] &&
        [ "$(main_pid)" != "$old" ] && [ "$(main_pid)" != 0 ]
}
# A second chip that acceld may not open, as a mode or DevicePolicy= can leave some: the lookup
# skips it (libgpiod's own chip iterator gave up on every chip when one could not be opened).
other_sim=/sys/kernel/config/gpio-sim/other
closed_chip=""
make_closed_chip() {
    mkdir -p "$other_sim/bank0" && echo 2 >"$other_sim/bank0/num_lines" && echo 1 >"$other_sim/live" ||
        return 1
    closed_chip=$(cat "$other_sim/bank0/chip_name")
    udevadm settle
    chgrp root "/dev/$closed_chip" && chmod 0600 "/dev/$closed_chip" &&
        stat -c '%n %U:%G %a' "/dev/$closed_chip"
}
check "a second gpio-sim chip that acceld may not open (root, mode 0600)" make_closed_chip
note "closed chip: $(stat -c '%n %U:%G %a' "/dev/$closed_chip" 2>&1)"
pid=$(main_pid)
systemctl restart acceld.service
check "acceld.service comes back after systemctl restart" wait_for 30 restarted "$pid"
check "accelctl status answers after the restart" timeout 20 accelctl status
check "after the restart acceld finds the gpio-sim chip past the closed one and waits on INT1" \
    wait_for_output 20 waits_on_int1

pid=$(main_pid)
restarts=$(systemctl show -P NRestarts acceld.service)
note "SIGSTOP to acceld ($pid), watchdog $(systemctl show -P WatchdogUSec acceld.service)"
if [ "$pid" -gt 1 ]; then
    kill -STOP "$pid"
    check "the watchdog restarts a stopped acceld" wait_for 60 restarted "$pid"
else
    not_ok "the watchdog restarts a stopped acceld (no main process to stop)"
fi
check "systemd counted the watchdog restart" \
    test "$(systemctl show -P NRestarts acceld.service)" -gt "$restarts"
check "the journal says the watchdog fired" \
    bash -c "journalctl -u acceld.service --no-pager | grep -i watchdog"
check "after the watchdog restart acceld waits on INT1 again" wait_for_output 20 waits_on_int1

note "restart and watchdog checked after $(elapsed) s"
# Users for the access checks: one outside group acceld, one in it, one also in acceld-admin (the
# package's administrators' group, the built-in socket.admin_group).
useradd --system --no-create-home --shell /usr/sbin/nologin outsider
useradd --system --no-create-home --shell /usr/sbin/nologin --groups acceld reader
useradd --system --no-create-home --shell /usr/sbin/nologin --groups acceld,acceld-admin administrator
# A free-mode calibration while the player turns the sensor through the 6 faces and then 6 edges of a
# box (181 = 256/sqrt(2)), each held 3.5 s after a 0.6 s turn: 49 s of poses in a 52 s session.
poses=("256 0 0" "-256 0 0" "0 256 0" "0 -256 0" "0 0 256" "0 0 -256"
    "181 181 0" "-181 0 181" "0 181 -181" "181 -181 0" "181 0 -181" "0 -181 -181")
calibrate_free() {
    timeout 180 accelctl calibrate --free --duration 52 --json >/tmp/calibrate.out 2>&1 &
    local client=$! pose
    wait_for 20 grep -q PROGRESS /tmp/calibrate.out # the session runs: start turning
    for pose in "${poses[@]}"; do
        play "$pose 3.5 0.6"
    done
    wait "$client"
    local rc=$?
    grep -E '"state":"(captured|rejected)"' /tmp/calibrate.out | jq -r .message 2>/dev/null | tail -n 14
    jq -c 'select(.class == "CALIBRATION") | {poses, residual_g, bias, matrix}' /tmp/calibrate.out 2>/dev/null
    tail -n 2 /tmp/calibrate.out
    local poses_captured
    poses_captured=$(jq -s '[.[] | select(.class == "CALIBRATION")] | last | .poses // 0' /tmp/calibrate.out)
    [ $rc -eq 0 ] && [ "$poses_captured" -ge 12 ] && [ -f /var/lib/acceld/calibration.json ]
}
stuck_before=$(sensor_counter reinits_by_cause.stuck_data)
check "a free calibration over the player's 12 poses captures 12 and writes calibration.json" \
    calibrate_free
stuck_after=$(sensor_counter reinits_by_cause.stuck_data)
check "no stuck-data re-initialisation during the calibration ($stuck_before before, $stuck_after after)" \
    test "$stuck_before" -ge 0 -a "$stuck_after" -eq "$stuck_before"
check "the calibration is in force" \
    test "$(timeout 10 accelctl calibration --json 2>/dev/null | jq .calibrated 2>/dev/null)" = true
ideal_sensor_found() { # the player is an ideal sensor: no bias, 256 counts per g on every axis
    local cal
    cal=$(timeout 10 accelctl calibration --json) || return 1
    jq -c '{bias, matrix, residual_g}' <<<"$cal"
    jq -e '(.bias | map(fabs) | max) < 2 and
        ([range(3) as $i | .matrix[$i][$i] * 256 - 1 | fabs] | max) < 0.01' <<<"$cal" >/dev/null
}
check "the calibration found the player's ideal sensor (bias < 2 counts, scale within 1 %)" ideal_sensor_found
note "calibration: $(cat /tmp/check.out)"

note "calibration checked after $(elapsed) s"
check "state directory /var/lib/acceld is acceld:acceld, mode 0750" \
    test "$(stat -c %U:%G:%a /var/lib/acceld)" = acceld:acceld:750
state_files_owned() { # acceld owns what it keeps, and only acceld may change it
    local found=0 file
    while IFS= read -r file; do
        found=1
        echo "$(stat -c '%U:%G:%a' "$file") $file"
        [ "$(stat -c %U "$file")" = acceld ] || return 1
        [ $((0$(stat -c %a "$file") & 022)) -eq 0 ] || return 1
    done < <(find /var/lib/acceld -mindepth 1)
    [ $found -eq 1 ] || { echo "no state file in /var/lib/acceld"; return 1; }
}
check "state files belong to acceld and only acceld may change them" state_files_owned
outsider_cannot_read_state() { # the 0750 directory keeps everyone outside group acceld out
    local out
    out=$(runuser -u outsider -- cat /var/lib/acceld/calibration.json 2>&1)
    echo "$out" | head -n 2
    grep -q 'Permission denied' <<<"$out"
}
check "a user outside group acceld cannot read the calibration" outsider_cannot_read_state

pid=$(main_pid)
check "reinstalling the package (an upgrade) restarts the daemon and keeps the edited conffile" \
    bash -c "timeout 120 dpkg -i /opt/acceld-test/acceld.deb && grep -q 'real-kernel test' /etc/acceld/acceld.toml"
check "the daemon runs the new installation" wait_for 30 restarted "$pid"

outsider_refused() {
    local out rc
    out=$(runuser -u outsider -- socat -u /dev/null "UNIX-CONNECT:$socket" 2>&1)
    rc=$?
    echo "$out"
    [ $rc -ne 0 ] && grep -q 'Permission denied' <<<"$out"
}
check "a user outside group acceld cannot connect" outsider_refused
check "accelctl status as that user fails" bash -c '! runuser -u outsider -- accelctl status'
check "a member of group acceld can read" runuser -u reader -- timeout 20 accelctl read --json
check "the package created the group acceld-admin" getent group acceld-admin
reader_refused_reset() { # reading is not administering: the calibration stays in force
    local rc
    runuser -u reader -- timeout 20 accelctl calibration reset
    rc=$?
    echo "exit $rc"
    [ $rc -eq 77 ] && [ "$(timeout 10 accelctl calibration --json | jq .calibrated)" = true ]
}
check "a plain member of acceld is refused calibration_reset (exit 77) and the calibration stays" \
    reader_refused_reset
admin_may_reset() {
    runuser -u administrator -- timeout 20 accelctl calibration reset &&
        [ "$(timeout 10 accelctl calibration --json | jq .calibrated)" = false ]
}
check "a member of acceld-admin may reset the calibration" admin_may_reset

# --- Power loss: the state directory on ext4 over device-mapper, the power cut at every step of the
# daemon's saves and accelctl's exports (tests/kernel/power-cut.sh). ---
# shellcheck source=tests/kernel/power-cut.sh
. /opt/acceld-test/power-cut.sh
power_cut_test
note "power cuts checked after $(elapsed) s"

# --- The MQTT bridge, as a user sets it up (docs/MQTT.md), against a mosquitto of its own on the
# guest's loopback with password authentication, the password given to the unit as a credential. The
# guest has no network link: the bridge must start without waiting for one. ---
mqtt_unit=acceld-mqtt.service
mqtt_failures_before=$failures
check "acceld-mqtt is installed, and its unit disabled until configured" \
    bash -c "command -v acceld-mqtt && test \"\$(systemctl is-enabled $mqtt_unit)\" = disabled"
not_started_unconfigured() { # ConditionPathExists=/etc/acceld/mqtt.toml
    timeout 30 systemctl start "$mqtt_unit" || return 1
    local state
    state=$(systemctl show -P ActiveState "$mqtt_unit"),$(systemctl show -P ConditionResult "$mqtt_unit")
    echo "ActiveState,ConditionResult: $state"
    [ "$state" = inactive,no ]
}
check "without /etc/acceld/mqtt.toml, systemctl start leaves it inactive (its condition fails)" \
    not_started_unconfigured
mqtt_dir=/run/acceld-test/mqtt
mqtt_port=18830
mqtt_user=guest
mqtt_secret=tilt-$RANDOM$RANDOM
mkdir -p "$mqtt_dir"
mosquitto_passwd -b -c "$mqtt_dir/passwd" "$mqtt_user" "$mqtt_secret"
chmod 0644 "$mqtt_dir/passwd" # mosquitto drops root for its own user before it reads it
printf 'listener %s 127.0.0.1\nallow_anonymous false\npassword_file %s\n' "$mqtt_port" "$mqtt_dir/passwd" \
    >"$mqtt_dir/mosquitto.conf"
mosquitto -c "$mqtt_dir/mosquitto.conf" >"$mqtt_dir/mosquitto.log" 2>&1 &
mosquitto_pid=$!
mqtt_sub() { mosquitto_sub -h 127.0.0.1 -p "$mqtt_port" -u "$mqtt_user" -P "$mqtt_secret" "$@"; }
check "a mosquitto broker with password authentication listens on 127.0.0.1:$mqtt_port" \
    wait_for 20 mosquitto_pub -h 127.0.0.1 -p "$mqtt_port" -u "$mqtt_user" -P "$mqtt_secret" -t ping -m ping
# A pose with a pitch to find again in the payloads: x = -128, z = 222 counts is pitch 30.0, roll 0.
check "accelctl read follows the player to a 30 degree pitch (-128, 0, 222)" follows_harness -128 0 222
install -m 0600 /dev/stdin /etc/acceld/mqtt.password <<<"$mqtt_secret"
mkdir -p "/etc/systemd/system/$mqtt_unit.d"
printf '[Service]\nLoadCredential=mqtt-password:/etc/acceld/mqtt.password\n' \
    >"/etc/systemd/system/$mqtt_unit.d/credentials.conf"
cat >/etc/acceld/mqtt.toml <<MQTT
# Written by the real-kernel test.
broker = "mqtt://127.0.0.1:$mqtt_port"
client_id = "guest"
rate_hz = 2
homeassistant = true
username = "$mqtt_user"
password_file = "/run/credentials/$mqtt_unit/mqtt-password"
MQTT
systemctl daemon-reload
mqtt_t0=$(date +%s%N)
check "systemctl enable --now acceld-mqtt" timeout 30 systemctl enable --now "$mqtt_unit"
note "systemctl enable --now took $((($(date +%s%N) - mqtt_t0) / 1000000)) ms"
check "acceld-mqtt is enabled and active (running)" \
    test "$(systemctl is-enabled "$mqtt_unit"),$(systemctl show -P ActiveState,SubState "$mqtt_unit" | paste -sd,)" \
    = enabled,active,running
runs_confined() { # a dynamic user, not root, in group acceld (the socket's), no devices
    local pid
    pid=$(systemctl show -P MainPID "$mqtt_unit")
    grep -E '^(Uid|Groups):' "/proc/$pid/status"
    [ "$(systemctl show -P DynamicUser "$mqtt_unit"),$(systemctl show -P DevicePolicy "$mqtt_unit")" = yes,closed ] &&
        [ "$(awk '/^Uid:/ { print $2 }' "/proc/$pid/status")" -ne 0 ] &&
        awk '/^Groups:/' "/proc/$pid/status" | grep -qw "$(getent group acceld | cut -d: -f3)"
}
check "the bridge runs as a dynamic user in group acceld, without devices" runs_confined
retained() { # retained TOPIC: the retained message on the topic, within 10 s
    mqtt_sub --retained-only -t "$1" -C 1 -W 10
}
availability_is() {
    local out
    out=$(retained acceld/guest/availability)
    echo "availability: $out"
    [ "$out" = "$1" ]
}
check "the bridge publishes availability online (retained)" availability_is online
tilt_published() { # 3 messages at 2 Hz: the pose's pitch and roll, |g| near 1, seq increasing
    local messages calibrated daemon_seq
    messages=$(mqtt_sub -t acceld/guest/tilt -C 3 -W 15) || return 1
    echo "$messages"
    calibrated=$(timeout 10 accelctl calibration --json | jq .calibrated)
    daemon_seq=$(timeout 10 accelctl read --json | jq .seq)
    echo "acceld: calibrated $calibrated, seq $daemon_seq"
    jq -se --argjson cal "$calibrated" --argjson now "$(date +%s)" --argjson dseq "$daemon_seq" '
        length == 3 and all(.[];
            (.pitch - 29.97 | fabs) < 1 and (.roll | fabs) < 1 and (.g | length) == 3 and
            (.g_norm - 1 | fabs) < 0.05 and .calibrated == $cal and .samples >= 1 and
            (.time - $now | fabs) < 10 and .seq <= $dseq) and
        .[0].seq < .[1].seq and .[1].seq < .[2].seq' <<<"$messages" >/dev/null
}
check "mosquitto_sub receives the player's tilt on acceld/guest/tilt (pitch 30, roll 0, seq rising)" \
    tilt_published
note "tilt: $(head -n1 /tmp/check.out)"
status_published() {
    local msg
    msg=$(retained acceld/guest/status) || return 1
    echo "$msg"
    jq -e '.acceld == "connected" and .sensor.state == "streaming" and .counters.broker_connects == 1 and
        .counters.acceld_connects == 1' <<<"$msg" >/dev/null
}
check "its retained status says acceld connected, the sensor streaming" status_published
discovery_published() {
    local msg
    msg=$(retained homeassistant/sensor/guest/pitch/config) || return 1
    echo "$msg"
    jq -e '.state_topic == "acceld/guest/tilt" and .availability_topic == "acceld/guest/availability" and
        .unique_id == "acceld_guest_pitch" and .value_template == "{{ value_json.pitch }}" and
        (.device.identifiers | index("acceld_guest"))' <<<"$msg" >/dev/null
}
check "Home Assistant's discovery config for pitch is retained" discovery_published
stopped_offline() {
    timeout 30 systemctl stop "$mqtt_unit" || return 1
    availability_is offline && [ "$(systemctl show -P Result "$mqtt_unit")" = success ]
}
check "systemctl stop acceld-mqtt leaves availability offline (retained), with a clean exit" stopped_offline
if [ "$failures" -ne "$mqtt_failures_before" ]; then # explain what the bridge's unit did
    note "acceld-mqtt: $(systemctl show -p ActiveState,SubState,Result,ExecMainCode,ExecMainStatus,NRestarts \
        "$mqtt_unit" | paste -sd' ')"
    systemctl status --no-pager -l "$mqtt_unit" 2>&1 | head -n 25 | sed 's/^/#   status: /'
    journalctl -u "$mqtt_unit" -b --no-pager -o short-monotonic 2>&1 | tail -n 30 | sed 's/^/#   journal: /'
    systemctl list-jobs --no-pager 2>&1 | head -n 10 | sed 's/^/#   jobs: /'
    tail -n 10 "$mqtt_dir/mosquitto.log" | sed 's/^/#   mosquitto: /'
fi
kill "$mosquitto_pid" 2>/dev/null
wait "$mosquitto_pid" 2>/dev/null
rm -r "/etc/systemd/system/$mqtt_unit.d" # the test's own drop-in; purge does not touch an admin's
note "MQTT bridge checked after $(elapsed) s"

kill "$player_pid" 2>/dev/null
wait "$player_pid" 2>/dev/null
note "$(tail -n1 "$player_dir/player.log")"
. /opt/acceld-test/iio.sh && iio_backend_test # the iio backend on Debian's adxl345_i2c and mma8452
if [ "$failures" -ne 0 ]; then
    journalctl -u acceld.service --no-pager -o cat 2>/dev/null | tail -n 30 | sed 's/^/#   journal: /'
fi

# --- Removal. ---
check "dpkg --purge acceld" timeout 120 dpkg --purge acceld
purged() {
    ! systemctl is-active acceld.socket && [ ! -e "$socket" ] && [ ! -e /var/lib/acceld ] &&
        [ ! -e /etc/acceld ] && [ ! -e /lib/systemd/system/acceld.service ] && ! command -v acceld &&
        [ ! -e /lib/systemd/system/acceld-mqtt.service ] && ! command -v acceld-mqtt
}
check "purge leaves no unit, socket, state or configuration behind" purged
bridge_forgotten() { # enabled above: purge removes the enablement and deb-systemd-helper's record of it
    local path left=0
    for path in /etc/systemd/system/multi-user.target.wants/acceld-mqtt.service \
        /etc/systemd/system/acceld-mqtt.service \
        /var/lib/systemd/deb-systemd-helper-enabled/acceld-mqtt.service.dsh-also \
        /var/lib/systemd/deb-systemd-helper-masked/acceld-mqtt.service; do
        if [ -e "$path" ] || [ -L "$path" ]; then
            echo "left behind: $(stat -c %N "$path")"
            left=1
        fi
    done
    [ $left -eq 0 ]
}
check "purge leaves acceld-mqtt neither enabled nor masked" bridge_forgotten

note "guest test finished after $(elapsed) s"
