# SPDX-License-Identifier: MIT
# Sourced by guest-test.sh once the daemon serves the sensor player's samples (it uses that script's
# check, note, play and follows_harness): the client libraries as a user meets them. Installs
# libacceld0, libacceld-dev and python3-acceld from their packages, builds the installed
# examples/tilt.c with pkg-config against the installed header and library, reads the player's tilt
# from the installed daemon with it and with examples/tilt.py, and removes the packages again.
client_debs=(/opt/acceld-test/libacceld0.deb /opt/acceld-test/libacceld-dev.deb /opt/acceld-test/python3-acceld.deb)
check "dpkg -i libacceld0, libacceld-dev and python3-acceld" timeout 120 dpkg -i "${client_debs[@]}"
multiarch=$(gcc -print-multiarch)
check "pkg-config finds acceld in /usr/lib/$multiarch" \
    bash -c "pkg-config --modversion acceld && test \"\$(pkg-config --variable=libdir acceld)\" = /usr/lib/$multiarch"
check "cc tilt.c \$(pkg-config --cflags --libs acceld) builds the installed example warning-free" \
    bash -c 'cc -Wall -Wextra -Werror /usr/share/doc/libacceld-dev/examples/tilt.c \
        $(pkg-config --cflags --libs acceld) -o /tmp/tilt'
# Debian 12 merged /usr: the loader may name the library by /lib/..., the same file.
check "tilt runs on the installed /usr/lib/$multiarch/libacceld.so.0" \
    bash -c "lib=\$(ldd /tmp/tilt | awk '\$1 == \"libacceld.so.0\" { print \$3 }') && test -n \"\$lib\" &&
        test \"\$(realpath \"\$lib\")\" = \"\$(realpath /usr/lib/$multiarch/libacceld.so.0)\""

# A roll of 30 degrees: y = 128, z = 222 counts (256 a g) is atan2(128, 222) = 29.97 degrees.
check "accelctl read follows the player to a 30 degree roll (0, 128, 222)" follows_harness 0 128 222
# reads_roll COMMAND...: the command's last line says roll 30 within a degree and pitch 0.
reads_roll() {
    local out
    out=$(timeout 30 "$@" 2>&1)
    echo "$out"
    awk 'END { if (!($2 > -1 && $2 < 1 && $4 > 29 && $4 < 31)) exit 1 }' <<<"$out"
}
check "tilt (libacceld) reads the player's roll from the installed daemon" reads_roll /tmp/tilt 5
note "tilt: $(tail -n1 /tmp/check.out)"
check "examples/tilt.py (python3-acceld) reads the same roll" \
    reads_roll python3 /usr/share/doc/python3-acceld/examples/tilt.py 5
check "the acceld module is python3-acceld's, byte-compiled at installation" \
    bash -c 'python3 -c "import acceld; print(acceld.__file__)" | grep -qx /usr/lib/python3/dist-packages/acceld/__init__.py &&
        ls /usr/lib/python3/dist-packages/acceld/__pycache__/*.pyc'
check "dpkg --purge of the client packages leaves none of their files" \
    bash -c 'timeout 120 dpkg --purge python3-acceld libacceld-dev libacceld0 &&
        ! test -e /usr/lib/python3/dist-packages/acceld -o -e /usr/include/acceld -o -e /usr/lib/'"$multiarch"'/libacceld.so.0'
check "accelctl read follows the player back to y-down (0, -256, 0)" follows_harness 0 -256 0
