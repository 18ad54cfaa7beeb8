#!/bin/bash
# SPDX-License-Identifier: MIT
# Power loss, emulated on the real kernel: sourced by guest-test.sh (whose check, ok, not_ok, note,
# wait_for, play and main_pid it uses, and $bus), with the package installed, the daemon configured
# and the sensor player running; one call, power_cut_test.
#
# The state directory goes on ext4 over device-mapper. Part 1: dm-log-writes records every write that
# reached the disk while the daemon (run by systemd) saves and resets calibrations and accelctl exports
# them, the saving process stopped by save_stepper.so after each write, fsync, rename and unlink of
# its save and the log marked there; log_replay then gives a fresh copy of the file system exactly
# what the disk held at each of those moments and after each write between them, and the daemon
# starts on it. Part 2: dm-flakey cuts the power under a running daemon at steps drawn at random: the
# table switched to drop writes, the daemon stopped, unmounted, restored, mounted, started again.
# After every cut the calibration in force must be the old or the new one, whole, never missing,
# never set aside as corrupt, and the export the old or the new file.
#
# An operation is one function pc_op_NAME, which runs it to its end (pc_step lets the stepper stop the
# process that saves), named in pc_operations with the subject it changes. A subject is one function
# pc_probe_NAME printing its value in one line, named in pc_subjects. Every subject is probed after
# every operation and after every cut: a cut inside an operation must find each subject as it was
# before the operation or after it, and as after it once the operation's last step had returned.
#
# Settings, from run.sh's environment: POWER_CUT_LIVE, the live cuts (4; the replayed ones are every disk
# state of the recording, 95 to 110); POWER_CUT_MIN, the fewest cuts in all (100: more live cuts make up
# what the replayed ones leave short); POWER_CUT_SEED (26), which draws them; POWER_CUT_KEEP, a directory
# (in the guest) to keep the log, the images and the plan in.

pc_root=/run/acceld-power # a tmpfs of its own: the images, the log, the stepper's log
pc_fs=$pc_root/fs         # the file system under test; its state/ is bound on the state directory
pc_state_dir=/var/lib/acceld
pc_export=$pc_fs/exports/calibration.json
pc_steps=$pc_root/run/steps.log # the stepper's log; it stops a process only while this file exists
pc_tools=/opt/acceld-test
pc_dropin=/etc/systemd/system/acceld.service.d/power-cut.conf
pc_size_mb=8
# NAME:SUBJECT, in order: the first export makes the file, the second replaces it; the first calibration
# replaces the old one, the second makes the file again after the reset; a zero reference makes
# level.json, clearing it removes the file.
pc_operations=(export:export calibrate:calibration export:export reset:calibration calibrate:calibration
    level_zero:level level_clear:level)
pc_subjects=(calibration export level)
# shellcheck disable=SC1091 # written by run.sh from its environment: POWER_CUT_SEED, POWER_CUT_LIVE...
[ -r /opt/acceld-test/power-cut.env ] && . /opt/acceld-test/power-cut.env
pc_seed=${POWER_CUT_SEED:-26}
pc_live_cuts=${POWER_CUT_LIVE:-4}
pc_min_cuts=${POWER_CUT_MIN:-100}
pc_socket=/run/acceld/acceld.sock # where the probes and operations ask: systemd's socket, or $pc_hand_socket
pc_hand_socket=$pc_root/run/acceld.sock

# --- Subjects: each prints its value in one line. ---
pc_load_report="" # what the daemon said it loaded as it started, until an operation runs
pc_probe_calibration() { # the calibration in force: "METHOD CREATED", or none
    local report=$pc_load_report
    if [ -n "$report" ]; then # just started: what it loaded, in its own words
        case $report in
        "calibration loaded from "*) report=${report##* (} report=${report%)} && echo "${report/, / }" ;;
        "no calibration file "*) echo none ;;
        *) echo "not loaded: $report" ;;
        esac
        return
    fi
    timeout 10 accelctl --socket "$pc_socket" calibration --json >"$pc_root/calibration.reply" 2>&1 || {
        echo "no answer: $(head -c 200 "$pc_root/calibration.reply")"
        return
    }
    jq -r 'if .calibrated then "\(.method) \(.created)" else "none" end' "$pc_root/calibration.reply"
}
pc_probe_export() { # the exported file, its text on one line (read without a process), or absent
    local text
    if [ -e "$pc_export" ]; then
        IFS= read -r -d '' text <"$pc_export"
        echo "${text//$'\n'/ }"
    else
        echo absent
    fi
}

pc_probe_level() { # the zero reference in force: "METHOD CREATED", none, or why one on file is not applied
    timeout 10 accelctl --socket "$pc_socket" level --json >"$pc_root/level.reply" 2>&1 || {
        echo "no answer: $(head -c 200 "$pc_root/level.reply")"
        return
    }
    jq -r 'select(.class == "LEVEL") |
        if .reference then "\(.method) \(.created)" elif .method then "not applied: \(.report)" else "none" end' \
        "$pc_root/level.reply"
}

pc_show() { # VALUE: short enough for a line (an export by the calibration it holds)
    if [[ $1 =~ \"created\":\ \"([^\"]*)\" ]]; then
        echo "a file of the calibration of ${BASH_REMATCH[1]}"
    else
        echo "${1:0:100}"
    fi
}

# --- Operations: each runs to its end; pc_step lets the stepper stop the process that saves. ---
pc_calibrations=0
pc_op_calibrate() { # a guided calibration on the six faces, off by a bias the fit must find
    local out=$pc_root/op.out rc try poser
    local -a biases=("8 -6 4" "-5 7 -3")
    # A loaded machine may keep the first VERSION past accelctl's 5 s, or starve the sensor for a
    # moment ("no samples"): then the session did not start, and it is asked for again.
    for try in 1 2 3; do
        wait_for 30 timeout 10 accelctl --socket "$pc_socket" read
        timeout 180 accelctl --socket "$pc_socket" calibrate --poses 6 --json >"$out" 2>&1 &
        pc_client=$!
        wait_for 20 grep -q PROGRESS "$out" && break
        wait "$pc_client"
        echo "calibrate, try $try: $(tail -n 1 "$out")"
    done
    # shellcheck disable=SC2086 # the bias is three words
    pc_turn_through_faces "$pc_client" ${biases[pc_calibrations++ % 2]} &
    poser=$!
    pc_step "$(pc_daemon_pid)" "$pc_client"
    rc=$?
    kill "$poser" 2>/dev/null
    wait "$poser" 2>/dev/null
    play "0 0 256 0 0.3"
    [ $rc -eq 0 ] || return $rc
    wait "$pc_client" || {
        tail -n 3 "$out"
        return 1
    }
}
# pc_turn_through_faces CLIENT BX BY BZ: the player turned through the six faces, again and again, each
# held past the still window and the capture (0.5 + 2.5 s), while CLIENT runs: a face the session
# missed (a loaded machine can starve it of samples) comes round again, one it has is refused.
pc_turn_through_faces() {
    local client=$1 bx=$2 by=$3 bz=$4 pose x y z
    while :; do
        for pose in "256 0 0" "-256 0 0" "0 256 0" "0 -256 0" "0 0 256" "0 0 -256"; do
            [ -e "/proc/$client" ] || return 0
            read -r x y z <<<"$pose"
            play "$((x + bx)) $((y + by)) $((z + bz)) 3.3 0.3"
            sleep 3.6
        done
    done
}
pc_op_export() { # accelctl writes the file itself, onto the same file system
    (
        export LD_PRELOAD=$pc_tools/save_stepper.so ACCELD_STEP_UNDER=$pc_fs/exports ACCELD_STEP_LOG=$pc_steps
        exec accelctl --socket "$pc_socket" calibration export "$pc_export"
    ) >"$pc_root/op.out" 2>&1 &
    pc_client=$!
    pc_step "$pc_client" "$pc_client" || return
    wait "$pc_client" || {
        cat "$pc_root/op.out"
        return 1
    }
}
# pc_daemon_op ARGS...: accelctl ARGS, a request the daemon answers with a save (or an unlink) of its own.
pc_daemon_op() {
    timeout 20 accelctl --socket "$pc_socket" "$@" >"$pc_root/op.out" 2>&1 &
    pc_client=$!
    pc_step "$(pc_daemon_pid)" "$pc_client" || return
    wait "$pc_client" || {
        cat "$pc_root/op.out"
        return 1
    }
}
pc_op_reset() { pc_daemon_op calibration reset; }

pc_op_level_zero() { # a relative zero on the player's still board (level.capture_s of samples)
    local out=$pc_root/op.out
    wait_for 30 timeout 10 accelctl --socket "$pc_socket" read
    timeout 120 accelctl --socket "$pc_socket" level zero >"$out" 2>&1 &
    pc_client=$!
    pc_step "$(pc_daemon_pid)" "$pc_client" || return
    wait "$pc_client" || {
        tail -n 3 "$out"
        return 1
    }
}
pc_op_level_clear() { pc_daemon_op level clear; }

declare -A pc_value=() # pc_value[KEY|SUBJECT]: the subject after operation KEY (0: before the first)
# pc_run_op NAME: the operation, again (twice at most) when accelctl gave up waiting for the daemon's
# first line, as a loaded machine makes it do: it then sent nothing, and the operation did not start.
pc_run_op() {
    local try rc
    for try in 1 2 3; do
        "pc_op_$1"
        rc=$?
        [ $rc -eq 0 ] || [ $rc -eq 2 ] && return $rc
        grep -q "waiting for the daemon's VERSION" "$pc_root/op.out" || return $rc
        echo "$1, try $try: $(tail -n 1 "$pc_root/op.out")"
    done
    return $rc
}
pc_probe_all() {       # KEY
    local subject
    for subject in "${pc_subjects[@]}"; do
        pc_value["$1|$subject"]=$("pc_probe_$subject")
    done
}

# --- The stepper's stops. ---
pc_pause() { read -rt "$1" -u "$pc_tick"; } # sleeps without a process: nothing ever comes on the FIFO
pc_proc_state() {                            # PID: its state letter (R, S, T...), nothing once gone
    local stat
    { read -r stat <"/proc/$1/stat"; } 2>/dev/null || return 0
    stat=${stat##*) }
    echo "${stat%% *}"
}
pc_steps_seen=0
pc_step_line=() # pc_step_line[N]: "OPERATION CALL PATH = RESULT" of the Nth step
pc_op=""        # the operation running
pc_on_step=pc_mark_step
pc_stepped="" # the process the stepper stopped last
# pc_step PID CLIENT: until CLIENT ends, at each stop of PID (the stepper's SIGSTOP after a step) runs
# $pc_on_step N and lets PID go on; status 2, PID left stopped, when pc_on_step says the power is cut.
pc_step() {
    local pid=$1 client=$2 state line rc deadline=$((SECONDS + 90))
    pc_load_report=""
    while :; do
        if [ "$(pc_proc_state "$pid")" = T ]; then
            pc_stepped=$pid
            rc=0
            while IFS= read -r line; do
                pc_steps_seen=$((pc_steps_seen + 1))
                pc_step_line[pc_steps_seen]="$pc_op ${line#after }"
                "$pc_on_step" "$pc_steps_seen" || rc=$?
            done < <(tail -n +$((pc_steps_seen + 1)) "$pc_steps")
            [ $rc -eq 2 ] && return 2
            kill -CONT "$pid"
        fi
        state=$(pc_proc_state "$client")
        [ -z "$state" ] || [ "$state" = Z ] && return 0
        if [ $SECONDS -ge $deadline ]; then
            kill -CONT "$pid"
            echo "the operation did not end in 90 s"
            return 1
        fi
        pc_pause 0.02
    done
}
pc_mark() { dmsetup message pc-log 0 mark "$1"; }
pc_mark_step() { pc_mark "step:$1"; }
pc_stepping() { # on|off: whether the stepper stops the processes that have it
    if [ "$1" = on ]; then
        install -o acceld -g acceld -m 0644 /dev/null "$pc_steps"
        pc_steps_seen=0
    else
        rm -f "$pc_steps"
    fi
}

# The kind of a step: write, fsync-file, fsync-dir, rename or unlink.
pc_step_kind() { # N
    local call path
    read -r _ call path _ <<<"${pc_step_line[$1]}"
    if [ "$call" = fsync ]; then
        case $path in
        "$pc_state_dir" | "$pc_fs/state" | "$pc_fs/exports") echo fsync-dir ;;
        *) echo fsync-file ;;
        esac
    else
        echo "$call"
    fi
}
declare -A pc_moment_after=(
    [write]="after write, before fsync" [fsync-file]="after fsync, before rename"
    [rename]="after rename, before the directory's fsync" [unlink]="after unlink, before the directory's fsync"
    [fsync-dir]="after the directory's fsync")
declare -A pc_moment_during=(
    [write]="before the save's write (other writes)" [fsync-file]="during the file's fsync"
    [rename]="during rename" [unlink]="during unlink" [fsync-dir]="during the directory's fsync")

# --- Devices, and the daemon. ---
pc_loop_data="" pc_loop_log="" pc_loop_check=""
pc_mount() { # DEVICE: the file system at $pc_fs, its state/ on the state directory
    mount -t ext4 "$1" "$pc_fs" && mount --bind "$pc_fs/state" "$pc_state_dir"
}
pc_unmount() {
    local rc=0
    if mountpoint -q "$pc_state_dir"; then umount "$pc_state_dir" || rc=1; fi
    if mountpoint -q "$pc_fs"; then umount "$pc_fs" || rc=1; fi
    return $rc
}
pc_daemon_start() { timeout 60 systemctl start acceld.service; }
pc_daemon_stop() {
    timeout 60 systemctl stop acceld.service 2>/dev/null
    systemctl reset-failed acceld.service 2>/dev/null
    return 0
}
pc_daemon_pid() { if [ -n "$pc_hand_pid" ]; then echo "$pc_hand_pid"; else main_pid; fi; }
pc_streaming() { [ "$(timeout 10 accelctl status --json | jq -r .sensor.state)" = streaming ]; }
# The daemon started by hand as the unit starts it (user acceld, groups i2c and gpio, the same
# configuration) on the file system under test, with a socket of its own: the same start as systemd's
# without the second or more that building the unit's sandbox takes under TCG. With "stepped", under
# the stepper. Its load report, once it says it started, in pc_load_report.
pc_hand_pid=""
pc_hand_start() { # [stepped]
    local line
    local -a preload=()
    [ "${1:-}" = stepped ] && preload=("LD_PRELOAD=$pc_tools/save_stepper.so")
    rm -f "$pc_hand_socket"
    : >"$pc_root/daemon.log" # emptied here: the child's own redirection may come after the first look
    env "${preload[@]}" ACCELD_STEP_UNDER="$pc_fs/state" ACCELD_STEP_LOG="$pc_steps" \
        setpriv --reuid=acceld --regid=acceld --groups=i2c,gpio -- acceld --config /etc/acceld/acceld.toml \
        --state-dir "$pc_fs/state" --socket "$pc_hand_socket" 2>>"$pc_root/daemon.log" &
    pc_hand_pid=$!
    pc_load_report=""
    local deadline=$((SECONDS + 30))
    while :; do
        while IFS= read -r line; do
            line=${line#<[0-9]>}
            case $line in
            "calibration loaded from "* | "no calibration file "* | "corrupt calibration file"* | "cannot read "* | \
                "calibration "*" not applied"*) pc_load_report=$line ;;
            "acceld "*" started")
                grep -q "removed .* left beside " "$pc_root/daemon.log" &&
                    pc_removed_temporaries=$((pc_removed_temporaries + 1))
                return 0 ;;
            esac
        done <"$pc_root/daemon.log"
        if ! kill -0 "$pc_hand_pid" 2>/dev/null || [ $SECONDS -ge $deadline ]; then
            tail -n 3 "$pc_root/daemon.log"
            pc_hand_stop KILL
            return 1
        fi
        pc_pause 0.02
    done
}
pc_hand_stop() { # [SIGNAL]
    [ -n "$pc_hand_pid" ] || return 0
    kill "-${1:-TERM}" "$pc_hand_pid" 2>/dev/null
    wait "$pc_hand_pid" 2>/dev/null
    pc_hand_pid=""
}

# The old calibration, as a user may have it: made on this sensor, with a bias of its own.
pc_old_calibration() {
    jq -n --arg bus "$bus" '{format: "acceld-calibration", version: 1,
        sensor: {bus: $bus, address: 83, devid: 229, range_g: 2, full_resolution: true, lsb_per_g: 256},
        created: "2025-06-01T12:00:00Z", method: "six-position", residual_g: 0.004, samples: 2400,
        poses: 6, units: "counts",
        matrix: [[0.00390625, 0, 0], [0, 0.00390625, 0], [0, 0, 0.00390625]], bias: [3, -2, 5]}'
}
pc_old_value="six-position 2025-06-01T12:00:00Z"

pc_attach() { # FILE: a loop device on it (a device just freed may still be busy: another try)
    for _ in 1 2 3 4 5; do
        losetup --find --show "$1" 2>/dev/null && return 0
        sleep 0.3
    done
    losetup --find --show "$1"
}
pc_ready=0
pc_setup() {
    modprobe loop && modprobe dm-mod && modprobe dm-log-writes && modprobe dm-flakey || return 1
    mkdir -p "$pc_root" && mount -t tmpfs -o size=160M,mode=0755 acceld-power "$pc_root" || return 1
    mkdir -p "$pc_fs" "$pc_root/run" && chown acceld:acceld "$pc_root/run" && mkfifo "$pc_root/tick" &&
        exec {pc_tick}<>"$pc_root/tick" || return 1
    truncate -s ${pc_size_mb}M "$pc_root/data.img" "$pc_root/check.img" &&
        truncate -s 32M "$pc_root/log.img" || return 1
    pc_loop_data=$(pc_attach "$pc_root/data.img") && pc_loop_log=$(pc_attach "$pc_root/log.img") &&
        pc_loop_check=$(pc_attach "$pc_root/check.img") || return 1
    # Inode tables and journal written now: the kernel's lazy init would write them during the test.
    mkfs.ext4 -q -F -b 4096 -L acceld-state -E nodiscard,lazy_itable_init=0,lazy_journal_init=0 \
        "$pc_loop_data" || return 1
    mount -t ext4 "$pc_loop_data" "$pc_fs" || return 1
    pc_old_calibration >"$pc_root/old-calibration.json"
    install -d -o acceld -g acceld -m 0750 "$pc_fs/state" && install -d -m 0755 "$pc_fs/exports" &&
        install -o acceld -g acceld -m 0644 "$pc_root/old-calibration.json" "$pc_fs/state/calibration.json" ||
        return 1
    umount "$pc_fs" || return 1
    cp "$pc_root/data.img" "$pc_root/base.img" # the disk as the log starts
    pc_ready=1
}

pc_cleanup() {
    pc_hand_stop KILL
    pc_daemon_stop
    pc_unmount
    dmsetup remove pc-log 2>/dev/null
    dmsetup remove pc-flakey 2>/dev/null
    local loop
    for loop in $pc_loop_data $pc_loop_log $pc_loop_check; do losetup -d "$loop"; done
    [ -n "${pc_tick:-}" ] && exec {pc_tick}<&-
    umount "$pc_root" 2>/dev/null
    pc_stepper_off
}

# The daemon as systemd runs it, under the stepper (which stops it only while the step log exists),
# without the watchdog: a daemon held still between the steps of its save would be killed for it.
pc_stepper_on() {
    mkdir -p "$(dirname "$pc_dropin")"
    printf '[Service]\nEnvironment=LD_PRELOAD=%s ACCELD_STEP_UNDER=%s ACCELD_STEP_LOG=%s\nReadWritePaths=%s\nWatchdogSec=0\n' \
        "$pc_tools/save_stepper.so" "$pc_state_dir" "$pc_steps" "$(dirname "$pc_steps")" >"$pc_dropin"
    systemctl daemon-reload
}
pc_stepper_off() {
    [ -e "$pc_dropin" ] || return 0
    rm -f "$pc_dropin"
    systemctl daemon-reload
}

# --- Checks after a cut. ---
declare -A pc_now=()   # each subject after a cut, the daemon started on what the disk held
declare -A pc_tally=() # pc_tally[PART|OPERATION|MOMENT|old or new]: cuts
pc_why=""
pc_cuts=0 pc_failed=0 pc_removed_temporaries=0 pc_export_temporaries=0
pc_ms_replay=0 pc_ms_mount=0 pc_ms_start=0 pc_ms_stop=0
# pc_start_after_cut [stepped]: the file system just mounted, starts the daemon by hand, probes every
# subject into pc_now and adds to pc_why what must hold whatever the moment and does not.
pc_start_after_cut() {
    local subject
    compgen -G "$pc_fs/exports/.calibration.json.acceld-save-*" >/dev/null &&
        pc_export_temporaries=$((pc_export_temporaries + 1))
    if ! pc_hand_start "$@" >"$pc_root/start.out" 2>&1; then
        pc_why+="the daemon did not start: $(head -c 300 "$pc_root/start.out"); "
        return
    fi
    for subject in "${pc_subjects[@]}"; do pc_now[$subject]=$("pc_probe_$subject"); done
    case $pc_load_report in "calibration loaded from "* | "no calibration file "*) ;;
    *) pc_why+="the daemon says: ${pc_load_report:-nothing on its calibration}; " ;;
    esac
    compgen -G "$pc_fs/state/calibration.json.corrupt-*" >/dev/null && pc_why+="a file set aside as corrupt; "
    compgen -G "$pc_fs/state/level.json.corrupt-*" >/dev/null && pc_why+="level.json set aside as corrupt; "
    compgen -G "$pc_fs/state/.calibration.json.acceld-save-*" >/dev/null &&
        pc_why+="a temporary file left after the start; "
    compgen -G "$pc_fs/state/.level.json.acceld-save-*" >/dev/null &&
        pc_why+="a temporary file of level.json left after the start; "
}
# pc_judge OLD NEW RULE CHANGED TALLY: pc_now against the subjects as before (key OLD) and after (key
# NEW) the operation, either where RULE is "either", else as after; adds to pc_why what is wrong, and
# counts the cut in pc_tally[TALLY|old or new] by the subject CHANGED, the one the operation changes.
pc_judge() {
    local old_key=$1 new_key=$2 rule=$3 changed=$4 tally=$5 subject old new got
    for subject in "${pc_subjects[@]}"; do
        old=${pc_value[$old_key|$subject]} new=${pc_value[$new_key|$subject]}
        if [ "${pc_now[$subject]}" = "$new" ]; then
            got=new
        elif [ "${pc_now[$subject]}" = "$old" ] && [ "$rule" = either ]; then
            got=old
        else
            pc_why+="$subject is '$(pc_show "${pc_now[$subject]}")' (before: '$(pc_show "$old")', after: '$(pc_show "$new")'); "
            continue
        fi
        [ "$subject" = "$changed" ] && pc_tally["$tally|$got"]=$((${pc_tally["$tally|$got"]:-0} + 1))
    done
}

# --- Part 1: a recording under dm-log-writes, replayed to every step and every write. ---
pc_recorded=0
pc_record() {
    local sectors=$((pc_size_mb * 2048)) entry k=0
    dmsetup create pc-log --table "0 $sectors log-writes $pc_loop_data $pc_loop_log" || return 1
    pc_mount /dev/mapper/pc-log || return 1
    pc_stepper_on
    pc_daemon_start || return 1
    wait_for 60 pc_streaming || {
        echo "the sensor does not stream: $(timeout 10 accelctl status --json | jq -c .sensor)"
        return 1
    }
    pc_probe_all 0
    [ "${pc_value[0|calibration]}" = "$pc_old_value" ] || {
        echo "the old calibration is not in force: ${pc_value[0|calibration]}"
        return 1
    }
    pc_stepping on
    pc_on_step=pc_mark_step
    pc_mark ready
    for entry in "${pc_operations[@]}"; do
        k=$((k + 1))
        pc_op=${entry%%:*}
        pc_mark "op:$k:begin"
        pc_run_op "$pc_op" || {
            echo "operation $k ($pc_op) failed"
            return 1
        }
        pc_probe_all $k
        pc_mark "op:$k:end"
        echo "after $pc_op: calibration ${pc_value[$k|calibration]}; export $(pc_show "${pc_value[$k|export]}");" \
            "level ${pc_value[$k|level]}"
    done
    pc_stepping off
    pc_daemon_stop
    pc_unmount && dmsetup remove pc-log && pc_recorded=1
}

# The disk states to cut at, from the log's entries: one line each, "END WRITES K RULE MOMENT": END
# entries replayed, WRITES of them writes (lines with the same WRITES are the same disk), K the
# operation, RULE "new" once its last step had returned (each subject must be as after it), "either"
# before; MOMENT what the saving process was doing.
pc_cut_plan() {
    local index flags rest writes=0 started=0
    local -a items=() # "END WRITES TYPE ARG" in log order
    while read -r index _ _ flags rest; do
        case $flags in
        M)
            case $rest in
            ready) started=1 ;;
            op:*:begin) items+=("$((index + 1)) $writes begin ${rest//[^0-9]/}") ;;
            op:*:end) items+=("$((index + 1)) $writes end ${rest//[^0-9]/}") ;;
            step:*) items+=("$((index + 1)) $writes step ${rest#step:}") ;;
            esac ;;
        *W* | *D*)
            writes=$((writes + 1))
            [ $started -eq 1 ] && items+=("$((index + 1)) $writes write -") ;;
        esac
    done <"$1"
    local i j end w type arg next kind k=0 in_op=0 rule=new
    for ((i = 0; i < ${#items[@]}; i++)); do
        read -r end w type arg <<<"${items[i]}"
        case $type in
        begin) k=$arg in_op=1 rule=either ;;
        end) in_op=0 rule=new ;;
        step)
            kind=$(pc_step_kind "$arg")
            [ "$kind" = fsync-dir ] && rule=new
            echo "$end $w $k $rule ${pc_moment_after[$kind]}" ;;
        write)
            if [ $in_op -eq 0 ]; then
                echo "$end $w $k new between operations, or at the unmount"
                continue
            fi
            next=""
            for ((j = i + 1; j < ${#items[@]}; j++)); do
                read -r _ _ type arg <<<"${items[j]}"
                [ "$type" = end ] && break
                [ "$type" = step ] && {
                    next=$arg
                    break
                }
            done
            if [ -n "$next" ]; then
                echo "$end $w $k $rule ${pc_moment_during[$(pc_step_kind "$next")]}"
            else
                echo "$end $w $k $rule after the directory's fsync"
            fi ;;
        esac
    done
}

pc_replay_whole() {
    "$pc_tools/log_replay" replay "$pc_root/log.img" "$pc_root/base.img" "$pc_loop_check" \
        "$(wc -l <"$pc_root/entries")" && cmp "$pc_root/data.img" "$pc_loop_check"
}

pc_replay_cuts() {
    local end w k rule moment last_w=-1 state_why="" t0 t1 t2 t3 op hold t_replay=$SECONDS
    pc_socket=$pc_hand_socket
    # Held open, the device keeps its page cache across the unmounts: each replay then compares
    # and rewrites it in memory instead of reading the whole device again.
    exec {hold}<"$pc_loop_check"
    while read -r end w k rule moment; do
        if [ "$w" != "$last_w" ]; then # a new disk state: replay it, mount it, start the daemon
            if [ "$last_w" != -1 ]; then
                t0=${EPOCHREALTIME/./}
                pc_hand_stop KILL
                umount "$pc_fs" || not_ok "could not unmount after the cut at $last_w writes"
                pc_ms_stop=$((pc_ms_stop + (${EPOCHREALTIME/./} - t0) / 1000))
            fi
            last_w=$w
            pc_cuts=$((pc_cuts + 1))
            [ $((pc_cuts % 25)) -eq 0 ] && note "$pc_cuts disk states so far, $((SECONDS - t_replay)) s"
            pc_why=""
            t0=${EPOCHREALTIME/./}
            "$pc_tools/log_replay" replay "$pc_root/log.img" "$pc_root/base.img" "$pc_loop_check" "$end" ||
                pc_why="the replay failed; "
            t1=${EPOCHREALTIME/./}
            if [ -z "$pc_why" ] && ! mount -t ext4 "$pc_loop_check" "$pc_fs"; then
                pc_why="the file system did not mount: $(dmesg | tail -n 1); "
            fi
            t2=${EPOCHREALTIME/./}
            [ -z "$pc_why" ] && pc_start_after_cut
            t3=${EPOCHREALTIME/./}
            pc_ms_replay=$((pc_ms_replay + (t1 - t0) / 1000))
            pc_ms_mount=$((pc_ms_mount + (t2 - t1) / 1000))
            pc_ms_start=$((pc_ms_start + (t3 - t2) / 1000))
            state_why=$pc_why
        fi
        pc_why=$state_why
        op=none:calibration
        [ "$k" -gt 0 ] && op=${pc_operations[k - 1]}
        [ -z "$pc_why" ] && pc_judge $((k > 0 ? k - 1 : 0)) "$k" "$rule" "${op#*:}" "replayed|$k ${op%%:*}|$moment"
        if [ -n "$pc_why" ]; then
            pc_failed=$((pc_failed + 1))
            not_ok "power cut after $end log entries (operation $k, ${op%%:*}, $moment): ${pc_why%; }"
        fi
    done <"$1"
    pc_hand_stop KILL
    mountpoint -q "$pc_fs" && umount "$pc_fs"
    exec {hold}<&-
    pc_socket=/run/acceld/acceld.sock
}

# --- Part 2: dm-flakey under a running daemon, the power cut at steps drawn at random. ---
pc_flakey_table() { # allow|drop
    local sectors=$((pc_size_mb * 2048))
    if [ "$1" = drop ]; then
        echo "0 $sectors flakey $pc_loop_check 0 0 180 1 drop_writes"
    else
        echo "0 $sectors flakey $pc_loop_check 0 180 0"
    fi
}
pc_flakey() { # allow|drop: the table switched under the mounted file system, which is not frozen
    dmsetup suspend --nolockfs pc-flakey && dmsetup load pc-flakey --table "$(pc_flakey_table "$1")" &&
        dmsetup resume pc-flakey
}
pc_live_step=0 pc_live_at=0 pc_live_kind=""
pc_cut_here() { # N: the stepper's Nth stop in this operation; at the drawn one, the power goes
    pc_live_step=$((pc_live_step + 1))
    [ "$pc_live_step" -eq "$pc_live_at" ] || return 0
    pc_live_kind=$(pc_step_kind "$1")
    pc_flakey drop || echo "the table did not switch to drop_writes"
    return 2
}
pc_live_moments=()
pc_live_cut() { # I: an export or a reset, the power cut at one of its steps drawn at random
    local i=$1 op steps rc rule changed subject
    if [ "$(pc_probe_calibration)" = none ]; then # nothing to export or reset: the old file back, synced
        install -o acceld -g acceld -m 0644 "$pc_root/old-calibration.json" "$pc_fs/state/calibration.json" &&
            sync -f "$pc_fs/state/calibration.json" && kill -HUP "$pc_hand_pid"
        pc_load_report=""
        wait_for 20 bash -c "[ \"\$(timeout 5 accelctl --socket $pc_socket calibration --json | jq .calibrated)\" = true ]"
    fi
    if [ $((RANDOM % 2)) -eq 0 ]; then op=export steps=4 changed=export; else op=reset steps=2 changed=calibration; fi
    pc_live_at=$((RANDOM % steps + 1)) pc_live_step=0 pc_live_kind=""
    pc_probe_all "live$i-old"
    for subject in "${pc_subjects[@]}"; do # what the operation does not change stays as it was
        pc_value["live$i-new|$subject"]=${pc_value[live$i-old|$subject]}
    done
    if [ $op = export ]; then
        timeout 10 accelctl --socket "$pc_socket" calibration export "$pc_root/expected.json" >/dev/null
        pc_value["live$i-new|export"]=$(pc_export=$pc_root/expected.json pc_probe_export)
    else
        pc_value["live$i-new|calibration"]=none
    fi
    pc_stepping on
    pc_op=$op pc_on_step=pc_cut_here
    pc_run_op "$op"
    rc=$?
    pc_stepping off
    if [ $rc -ne 2 ]; then
        pc_why+="$op ended (status $rc) without reaching step $pc_live_at of $steps; "
        return
    fi
    # The power is gone: what the processes do from here on reaches nothing. They run on, and the
    # daemon is stopped.
    kill -CONT "$pc_stepped"
    wait "$pc_client"
    pc_hand_stop KILL
    umount "$pc_fs" || pc_why+="could not unmount; "
    pc_flakey allow || pc_why+="could not restore the table; "
    mount -t ext4 /dev/mapper/pc-flakey "$pc_fs" || pc_why+="the file system did not mount; "
    [ -z "$pc_why" ] && pc_start_after_cut stepped
    rule=either
    [ "$pc_live_kind" = fsync-dir ] && rule=new
    pc_live_moments+=("$op ${pc_moment_after[$pc_live_kind]:-?}")
    [ -z "$pc_why" ] && pc_judge "live$i-old" "live$i-new" "$rule" $changed "live|$op|${pc_moment_after[$pc_live_kind]}"
}
pc_live() {
    local i
    "$pc_tools/log_replay" replay "$pc_root/log.img" "$pc_root/base.img" "$pc_loop_check" 0 &&
        dmsetup create pc-flakey --table "$(pc_flakey_table allow)" &&
        mount -t ext4 /dev/mapper/pc-flakey "$pc_fs" || return 1
    pc_socket=$pc_hand_socket
    pc_why=""
    pc_start_after_cut stepped
    [ -z "$pc_why" ] || return 1
    RANDOM=$pc_seed
    for i in $(seq 1 "$pc_live_cuts"); do
        pc_why=""
        pc_live_cut "$i"
        pc_cuts=$((pc_cuts + 1))
        if [ -n "$pc_why" ]; then
            pc_failed=$((pc_failed + 1))
            not_ok "live power cut $i (${pc_live_moments[i - 1]:-}): ${pc_why%; }"
        fi
    done
    pc_hand_stop TERM
    pc_socket=/run/acceld/acceld.sock
    umount "$pc_fs" && dmsetup remove pc-flakey
}

power_cut_test() {
    local t_start t_part key replayed
    t_start=$SECONDS
    note "power cuts: ext4 over dm-log-writes and dm-flakey, seed $pc_seed"
    pc_daemon_stop
    check "loop, dm-log-writes and dm-flakey load; a ${pc_size_mb} MiB ext4 holds the old calibration" pc_setup
    if [ "$pc_ready" -ne 1 ]; then
        pc_cleanup
        pc_daemon_start
        return
    fi
    check "export, calibrate, export, reset, calibrate, level zero and level clear on it under dm-log-writes, every step marked" pc_record
    grep '^after ' /tmp/check.out | sed 's/^/# /'
    if [ "$pc_recorded" -eq 1 ]; then
        local i
        for i in $(seq 1 "$pc_steps_seen"); do note "step $i: ${pc_step_line[i]}"; done
        "$pc_tools/log_replay" list "$pc_root/log.img" >"$pc_root/entries" || not_ok "the log cannot be read"
        check "the whole log replayed onto the disk as it began gives the disk as the recording left it" \
            pc_replay_whole
        [ -n "${POWER_CUT_KEEP:-}" ] && mkdir -p "$POWER_CUT_KEEP" &&
            cp "$pc_root/log.img" "$pc_root/base.img" "$pc_root/data.img" "$pc_root/entries" "$POWER_CUT_KEEP/"
        pc_cut_plan "$pc_root/entries" >"$pc_root/plan"
        [ -n "${POWER_CUT_KEEP:-}" ] && cp "$pc_root/plan" "$POWER_CUT_KEEP/"
        note "the log: $(wc -l <"$pc_root/entries") entries, $(awk '$4 ~ /W/' "$pc_root/entries" | wc -l)" \
            "writes; $(wc -l <"$pc_root/plan") moments at $(cut -d' ' -f2 "$pc_root/plan" | sort -u | wc -l)" \
            "disk states; recorded in $((SECONDS - t_start)) s"
        t_part=$SECONDS
        pc_replay_cuts "$pc_root/plan"
        [ "$pc_cuts" -gt 0 ] && note "per cut: replay $((pc_ms_replay / pc_cuts)) ms, mount $((pc_ms_mount / pc_cuts))" \
            "ms, start and probe $((pc_ms_start / pc_cuts)) ms, stop and unmount $((pc_ms_stop / pc_cuts)) ms"
        note "$pc_cuts disk states replayed, the daemon started on each, in $((SECONDS - t_part)) s"
        replayed=$pc_cuts
        # The recording's disk states vary with the writes its saves took: live cuts make up the rest.
        [ $((replayed + pc_live_cuts)) -lt "$pc_min_cuts" ] && pc_live_cuts=$((pc_min_cuts - replayed))
        t_part=$SECONDS
        pc_live || not_ok "the live power cuts could not be set up: ${pc_why%; }"
        note "$((pc_cuts - replayed)) live cuts in $((SECONDS - t_part)) s: $(printf '%s; ' "${pc_live_moments[@]}")"
        note "after the cuts: $pc_removed_temporaries times a temporary file the daemon removed at its start," \
            "$pc_export_temporaries times an export's temporary file left beside the export"
        for key in "${!pc_tally[@]}"; do echo "$key: ${pc_tally[$key]}"; done | sort | sed 's/^/#   /'
        [ "$pc_cuts" -ge "$pc_min_cuts" ] || not_ok "only $pc_cuts power cuts, fewer than $pc_min_cuts"
        [ "$pc_failed" -eq 0 ] &&
            ok "$pc_cuts power cuts ($replayed replayed, $((pc_cuts - replayed)) live): after each the daemon started and every subject was the old or the new, whole"
    fi
    pc_cleanup
    pc_daemon_start
    note "power cuts done in $((SECONDS - t_start)) s"
}
