# SPDX-License-Identifier: MIT
# The iio backend on Debian's own drivers: iio_backend_test, called by guest-test.sh once the i2c-dev
# checks are done (it uses that script's check, wait_for, note... and the installed package). Two parts from two vendors:
# - Analog Devices' ADXL345 through adxl345_i2c, on QEMU's SMBus EEPROM at 0x53, which run.sh's ACPI
#   table describes as "ADS0345" (Debian 6.1's adxl345 core refuses a device made through new_device);
# - NXP's MMA8452 through mma8452, on an i2c-stub device at 0x1d, whose probe checks WHO_AM_I (0x0d) and
#   waits for its reset bit (CTRL_REG2 0x40) to clear: i2c-stub banks that bit out of the register.
# For each: the i2c-dev backend's EBUSY gives the two lines of configuration, the installed acceld reads
# the device with them, and a six-pose calibration driven through the data registers (tests/kernel/
# iio_player.c) is saved, applied, and refused by the other device. Leaves i2c-stub, the config and the
# daemon (stopped; its socket listening) as it found them.
iio_dir=/run/acceld-test/iio

adapter_named() { # the i2c-N number of the adapter whose name starts with $1
    local a
    for a in /sys/bus/i2c/devices/i2c-*; do
        case "$(cat "$a/name" 2>/dev/null)" in "$1"*) echo "${a##*-}" && return 0 ;; esac
    done
    return 1
}
iio_named() { # the sysfs directory of the IIO device named $1
    local d
    for d in /sys/bus/iio/devices/iio:device*; do
        [ "$(cat "$d/name" 2>/dev/null)" = "$1" ] && echo "$d" && return 0
    done
    return 1
}
write_config() { # backend, then the backend's lines
    local backend=$1
    shift
    {
        echo "# Written by the real-kernel test (iio.sh)."
        echo "[daemon]"
        echo 'log_level = "debug"'
        echo "[sensor]"
        echo "backend = \"$backend\""
        printf '%s\n' "$@"
        echo "[calibration]"
        echo "capture_s = 2"
    } >/etc/acceld/acceld.toml
}
restart_daemon() {
    systemctl restart acceld.service && wait_for 30 timeout 10 accelctl status
}
sensor_json() { timeout 10 accelctl status --json 2>/dev/null | jq -c ".sensor | $1"; }
ebusy_names_iio() { # the i2c-dev backend on a part a driver owns: its error gives the iio lines
    local error
    error=$(timeout 10 accelctl status --json | jq -r .sensor.last_error)
    echo "last_error: $error"
    grep -q 'Device or resource busy' <<<"$error" && grep -q "driver owns this address" <<<"$error" &&
        grep -qF 'backend = "iio"' <<<"$error" && grep -qF "iio_device = \"$1\"" <<<"$error"
}
streams_through_iio() { # name mode: streaming, the backend and mode, samples counted
    local st
    st=$(timeout 10 accelctl status --json) || return 1
    jq -c '.sensor | {state, backend, mode, mode_note, rate_hz, achieved_hz, native_hz, averaging,
        sampling_frequency, sampling_frequency_requested, sampling_frequency_note, scale, lsb_per_g,
        range_g, timestamps, last_error, counters: (.counters | {samples, lost_device_samples,
        missed_polls, read_errors, reinits})}' <<<"$st"
    jq -e --arg name "$1" --arg mode "$2" '.sensor | .state == "streaming" and .backend == "iio" and
        .mode == $mode and .device.name == $name and .counters.samples > 0' <<<"$st" >/dev/null
}
# play X Y Z: the player's next pose.
iio_play() { timeout 5 bash -c "echo '$*' >$iio_dir/player.control"; }
start_player() { # bus address layout: plays the part at rest, z up, until stop_player
    rm -f "$iio_dir/player.control"
    mkfifo "$iio_dir/player.control"
    local g=$counts_per_g
    /opt/acceld-test/iio_player --bus "/dev/i2c-$1" --address "$2" --layout "$3" --rate 25 \
        --control "$iio_dir/player.control" 0 0 "$g" >"$iio_dir/player-$3.log" 2>&1 &
    iio_player_pid=$!
}
stop_player() {
    kill "$iio_player_pid" 2>/dev/null
    wait "$iio_player_pid" 2>/dev/null
    note "$(tail -n1 "$iio_dir/player-$1.log")"
}
reads_pose() { # x y z in counts: accelctl read's raw counts within 4 of them, and calibrated when $4
    local sample deadline=$(($(date +%s) + 20))
    while [ "$(date +%s)" -lt "$deadline" ]; do
        sample=$(timeout 10 accelctl read --json 2>/dev/null)
        if [ -n "$sample" ] && jq -e --argjson x "$1" --argjson y "$2" --argjson z "$3" --argjson cal "${4:-false}" \
            '([.raw[0] - $x, .raw[1] - $y, .raw[2] - $z] | map(fabs) | max) < 4 and
             (if $cal then .calibrated and ((.g | map(. * .) | add | sqrt) - 1 | fabs) < 0.02 else true end)' \
            <<<"$sample" >/dev/null 2>&1; then
            echo "$sample"
            return 0
        fi
        sleep 0.3
    done
    echo "last sample: $sample"
    return 1
}
# calibrate_six NAME: accelctl calibrate --poses 6, the player turned to each face it asks for.
calibrate_six() {
    local out=$iio_dir/calibrate-$1.out g=$counts_per_g asked="" instruction pose
    timeout 240 accelctl calibrate --poses 6 --json >"$out" 2>&1 &
    local client=$!
    while kill -0 "$client" 2>/dev/null; do
        instruction=$(jq -r 'select(.class == "PROGRESS") | .instruction // empty' "$out" 2>/dev/null | tail -n1)
        if [ -n "$instruction" ] && [ "$instruction" != "$asked" ]; then
            asked=$instruction
            pose=$(sed -n 's/.*its \([+-]\)\([XYZ]\) axis points straight up.*/\1\2/p' <<<"$instruction")
            case "$pose" in
            +X) iio_play "$g 0 0" ;; -X) iio_play "-$g 0 0" ;;
            +Y) iio_play "0 $g 0" ;; -Y) iio_play "0 -$g 0" ;;
            +Z) iio_play "0 0 $g" ;; -Z) iio_play "0 0 -$g" ;;
            esac
        fi
        sleep 0.3
    done
    wait "$client"
    local rc=$?
    iio_play "0 0 $g" # back at rest, z up, for the checks after
    jq -r 'select(.state == "captured" or .state == "rejected") | .message' "$out" 2>/dev/null | tail -n 8
    jq -c 'select(.class == "CALIBRATION") | {applied, poses: .fit.poses, residual_g, bias, sensor}' "$out"
    tail -n 2 "$out"
    [ $rc -eq 0 ] && jq -se --arg name "$1" '[.[] | select(.class == "CALIBRATION")] | last |
        .applied and .sensor.iio_name == $name and (.sensor.iio_scale | length) > 0' "$out" >/dev/null
}
calibration_in_force() { # NAME: saved with the device's identity, applied, and found the ideal sensor
    local cal
    cal=$(timeout 10 accelctl calibration --json) || return 1
    jq -c '{calibrated, sensor, bias, matrix, residual_g}' <<<"$cal"
    jq -e --arg name "$1" --argjson g "$counts_per_g" '.calibrated and .sensor.iio_name == $name and
        (.bias | map(fabs) | max) < 3 and ([range(3) as $i | .matrix[$i][$i] * $g - 1 | fabs] | max) < 0.01' \
        <<<"$cal" >/dev/null &&
        jq -e --arg name "$1" '.sensor.iio_name == $name' /var/lib/acceld/calibration.json >/dev/null
}
not_applied_from() { # OTHER: the calibration file made on OTHER is kept and not applied, saying why
    local cal
    cal=$(timeout 10 accelctl status --json | jq -c .calibration) || return 1
    echo "$cal" | head -c 400
    jq -e --arg other "$1" '(.calibrated | not) and (.report | contains("it was made on " + $other))' \
        <<<"$cal" >/dev/null && [ -f /var/lib/acceld/calibration.json ]
}
sampling_frequency_writable() { # DIR: the udev rule gave group acceld the rate attribute
    local f
    f=$(ls "$1"/sampling_frequency "$1"/in_accel_sampling_frequency 2>/dev/null | head -n1)
    stat -c '%n %U:%G %a' "$f"
    [ "$(stat -c %G "$f")" = acceld ] && [ $((0$(stat -c %a "$f") & 020)) -ne 0 ]
}

iio_backend_test() {
    local iio_started iio_failures_before
    iio_started=$(date +%s)
    note "--- the iio backend on Debian's adxl345_i2c and mma8452"
    iio_failures_before=$failures
    mkdir -p "$iio_dir"
    cp /etc/acceld/acceld.toml "$iio_dir/acceld.toml.before"
    systemctl stop acceld.service

    # --- ADXL345 (Analog Devices) through adxl345_i2c. ---
    smbus=$(adapter_named "SMBus I801")
    note "QEMU's SMBus is i2c-$smbus; its ACPI device: $(ls /sys/bus/i2c/devices/ | grep -i ads0345 | head -n1)"
    # QEMU answers an I2C block read of two bytes with the second as 0: the driver's regmap then reads byte
    # by byte (FEATURE_I2C_BLOCK_READ, bit 3, disabled).
    reload_i801() { modprobe -r i2c_i801 && modprobe i2c_i801 disable_features=0x8 && udevadm settle; }
    check "i2c_i801 reloaded without I2C block reads" reload_i801
    smbus=$(adapter_named "SMBus I801")
    i2cset -y "$smbus" 0x53 0x00 0xe5 # DEVID first
    i2cset -y "$smbus" 0x53 0x2c 0x0a # BW_RATE 100 Hz, as the part comes up
    bind_adxl345() {
        modprobe adxl345_i2c
        [ -e /sys/bus/i2c/drivers/adxl345_i2c/i2c-ADS0345:00 ] ||
            echo i2c-ADS0345:00 >/sys/bus/i2c/drivers/adxl345_i2c/bind
        udevadm settle
        iio_named adxl345
    }
    check "Debian's adxl345_i2c binds to the ACPI-described ADXL345 (DEVID 0xe5) and makes an IIO device" \
        wait_for 10 bind_adxl345
    adxl_dir=$(iio_named adxl345)
    note "adxl345: $adxl_dir -> $(readlink -f "$adxl_dir"), driver $(basename "$(readlink -f "$adxl_dir/../driver")")"
    check "the package's udev rule gave group acceld the adxl345's rate attribute" sampling_frequency_writable "$adxl_dir"
    counts_per_g=256
    start_player "$smbus" 0x53 adxl345

    write_config i2c-dev "bus = \"/dev/i2c-$smbus\"" "address = 0x53"
    restart_daemon
    check "the i2c-dev backend, refused by the bound driver (EBUSY), names the iio backend and iio_device" \
        wait_for_output 20 ebusy_names_iio adxl345

    # The two lines, with a rate the emulated SMBus keeps up with under TCG (10 Hz: 50 Hz polls).
    write_config iio 'iio_device = "adxl345"' "rate_hz = 10"
    adxl_t0=$(date +%s)
    check "acceld restarts with backend iio" restart_daemon
    check "it reads the adxl345 by sysfs polling (the driver has no buffer)" wait_for_output 30 streams_through_iio adxl345 sysfs
    note "adxl345 status: $(cat /tmp/wait.out)"
    check "it set sampling_frequency to 50 Hz, the driver's listed rate for 10 Hz x 5" \
        test "$(sensor_json .sampling_frequency)" = 50
    check "accelctl read gives the played pose (0, 0, 256)" reads_pose 0 0 256
    check "a six-pose calibration through the adxl345's data registers is saved and applied" calibrate_six adxl345
    check "the adxl345's calibration is in force, tied to it, and found the player's ideal sensor" \
        calibration_in_force adxl345
    note "$(cat /tmp/check.out | head -c 600)"
    check "calibrated samples flow from the adxl345 (|g| within 2 %)" reads_pose 0 0 256 true
    note "adxl345: $(sensor_json '{achieved_hz, native_hz, averaging, counters}') after $(($(date +%s) - adxl_t0)) s"
    systemctl stop acceld.service
    stop_player adxl345

    # --- MMA8452 (NXP) through mma8452, on i2c-stub at 0x1d. ---
    stub_banks() {
        modprobe -r i2c-stub &&
            modprobe i2c-stub chip_addr=0x53,0x1d bank_reg=0,0x2b bank_mask=0,0x40 bank_start=0,0x2b bank_end=0,0x2b
    }
    check "i2c-stub reloaded with a chip at 0x1d whose reset bit reads back cleared" stub_banks
    stub=$(adapter_named "SMBus stub driver")
    i2cset -y "$stub" 0x1d 0x0d 0x2a # WHO_AM_I: MMA8452
    i2cset -y "$stub" 0x1d 0x00 0x0f # STATUS: data ready
    bind_mma8452() {
        modprobe mma8452 && echo mma8452 0x1d >"/sys/bus/i2c/devices/i2c-$stub/new_device" && udevadm settle &&
            wait_for 10 iio_named mma8452
    }
    check "Debian's mma8452 probes the i2c-stub device at 0x1d (WHO_AM_I 0x2a) and makes an IIO device" bind_mma8452
    mma_dir=$(iio_named mma8452)
    note "mma8452: $mma_dir, scale $(cat "$mma_dir/in_accel_scale"), buffer $(ls -d "$mma_dir"/buffer* 2>/dev/null | paste -sd' '), trigger '$(cat "$mma_dir/trigger/current_trigger" 2>/dev/null)'"
    check "the package's udev rule gave group acceld the mma8452's rate attribute" sampling_frequency_writable "$mma_dir"
    counts_per_g=1024
    start_player "$stub" 0x1d mma8452

    write_config i2c-dev "bus = \"/dev/i2c-$stub\"" "address = 0x1d"
    restart_daemon
    check "the i2c-dev backend on the mma8452 names its driver's IIO device too" wait_for_output 20 ebusy_names_iio mma8452

    write_config iio 'iio_device = "mma8452"' "rate_hz = 40"
    mma_t0=$(date +%s)
    check "acceld restarts with backend iio on the mma8452" restart_daemon
    check "it reads the mma8452 by sysfs polling" wait_for_output 30 streams_through_iio mma8452 sysfs
    note "mma8452 status: $(cat /tmp/wait.out)"
    check "the buffer is not used, for want of a trigger, and status says so" \
        bash -c "timeout 10 accelctl status --json | jq -e '.sensor.mode_note | contains(\"no trigger\")'"
    check "it set sampling_frequency to 200 Hz (40 Hz x 5)" test "$(sensor_json .sampling_frequency)" = 200
    check "the adxl345's calibration is not applied to the mma8452" not_applied_from adxl345
    check "accelctl read gives the played pose (0, 0, 1024)" reads_pose 0 0 1024
    check "a six-pose calibration through the mma8452's data registers is saved and applied" calibrate_six mma8452
    check "the mma8452's calibration is in force, tied to it, and found the player's ideal sensor" \
        calibration_in_force mma8452
    note "$(cat /tmp/check.out | head -c 600)"
    check "calibrated samples flow from the mma8452 (|g| within 2 %)" reads_pose 0 0 1024 true
    note "mma8452: $(sensor_json '{achieved_hz, native_hz, averaging, counters}') after $(($(date +%s) - mma_t0)) s"

    if [ "$failures" -ne "$iio_failures_before" ]; then
        journalctl -u acceld.service --no-pager -o cat 2>/dev/null | tail -n 30 | sed 's/^/#   journal: /'
        dmesg | grep -iE 'adxl|mma|i2c|iio' | tail -n 15 | sed 's/^/#   dmesg: /'
    fi

    # --- As it was. ---
    systemctl stop acceld.service
    stop_player mma8452
    echo 0x1d >"/sys/bus/i2c/devices/i2c-$stub/delete_device"
    echo i2c-ADS0345:00 >/sys/bus/i2c/drivers/adxl345_i2c/unbind 2>/dev/null
    modprobe -r i2c-stub && modprobe i2c-stub chip_addr=0x53
    cp "$iio_dir/acceld.toml.before" /etc/acceld/acceld.toml
    rm -f /var/lib/acceld/calibration.json
    note "iio backend checked in $(($(date +%s) - iio_started)) s"
}
