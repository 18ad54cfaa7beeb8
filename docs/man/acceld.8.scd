acceld(8)
; SPDX-License-Identifier: MIT

# NAME

acceld - serve calibrated tilt from an ADXL345 accelerometer on a Unix socket

# SYNOPSIS

*acceld* [*--config* _FILE_] [*--socket* _PATH_] [*--state-dir* _DIR_] [*--log-level* _LEVEL_]

*acceld* *--simulate*[=_SCENARIO_] | *--replay* _FILE_ [_OPTIONS_]

*acceld* *--version*

# DESCRIPTION

*acceld* samples an ADXL345 accelerometer over an I2C bus (*/dev/i2c-*_N_, through the i2c-dev
interface), applies the calibration it keeps for that sensor and serves calibrated acceleration, pitch
and roll as newline-delimited JSON on a Unix stream socket. Any process that may connect to the socket
can read samples, stream them, ask for the daemon's status and run a calibration; *accelctl*(1) is the
command-line client, and the protocol is simple enough for *socat*(1) or *nc*(1).

The daemon takes samples from the sensor's 32-entry FIFO when its interrupt pin (INT1 or INT2) signals a
watermark on a GPIO line, or on a timer when no pin is wired. It retries failed I2C transfers, and
re-initialises the sensor when it vanishes, is re-powered, loses a register value or delivers stuck
data; while the sensor is absent it keeps serving and says so in its status.

A calibration maps raw counts *h* to acceleration *g* = *K* (*h* - *b*), with a 3x3 matrix *K* and a bias
*b* fitted to still orientations of the sensor (*accelctl calibrate*). It is written atomically to
_calibration.json_ in the state directory, tied to the sensor it was made on (bus, address, range,
resolution), and loaded again at start and on *SIGHUP*.

Under systemd, *acceld.socket* holds the socket and starts *acceld.service* on the first connection;
the daemon reports *READY=1* and its status line with *sd_notify*(3) and pings the watchdog while samples
flow. Started by hand, it creates the socket itself (*socket.path*). Log messages go to standard error
with *sd-daemon*(3) priority prefixes, so the journal keeps their levels.

# OPTIONS

*--config* _FILE_
	Read the configuration from _FILE_ (default: _/etc/acceld/acceld.toml_). When the default file
	does not exist the built-in defaults are used; a file named with *--config* must exist, and
	_/dev/null_ names the built-in defaults. The keys are described in *acceld.toml*(5).

*--socket* _PATH_
	Listen on _PATH_ instead of *socket.path*. Ignored when systemd passes the socket.

*--state-dir* _DIR_
	Keep _calibration.json_ in _DIR_ instead of *daemon.state_dir*.

*--log-level* _LEVEL_
	Log messages up to _LEVEL_: *error*, *warning*, *notice*, *info* or *debug* (overrides
	*daemon.log_level*).

*--simulate*[=_SCENARIO_]
	Run on the simulated ADXL345, a register-level model behind the same I2C interface as the real
	one, instead of a bus. _SCENARIO_ is the simulated motion: *level* (the default), *poses*,
	*sweep*, *tumble* or *tilt* (a slow tilt to 10 degrees of pitch at 2 degrees/s and back, 5 s at
	each end, looping: what tilt alarms are tried on). A calibration session turns the simulated
	device to each requested orientation itself, so it completes unattended.

*--replay* _FILE_
	Play a recording of raw counts (CSV with the columns *t,x,y,z*) through the simulated ADXL345.
	Excludes *--simulate*.

*--version*
	Print the version and exit.

*-h*, *--help*
	Print a summary of the options and exit.

# SIGNALS

*SIGTERM*, *SIGINT*
	Stop: the clients are disconnected, a socket the daemon created is removed.

*SIGHUP*
	Load _calibration.json_ again (not while a calibration is running).

# EXIT STATUS

*0*
	Stopped by a signal, or *--help* or *--version*.

*1*
	A failure while running (the event loop could not be set up or failed).

*64*
	Usage error: an unknown option, *--simulate* with *--replay*, an unknown log level.

*69*
	Unavailable: the socket could not be opened, or the file named by *--replay* does not exist. (A
	missing bus or sensor is not an error: the daemon serves and reports the sensor as absent.)

*78*
	Configuration error: the configuration file could not be read, holds an unknown key or an
	impossible value (the message names the file, the line and the key), or the sensor could not be
	set up as configured.

# FILES

_/etc/acceld/acceld.toml_
	The configuration, see *acceld.toml*(5).

_/var/lib/acceld/calibration.json_
	The calibration in force (*daemon.state_dir*).

_/var/lib/acceld/level.json_
	The zero reference in force (*accelctl level zero*): the raw captures it is computed from, saved
	atomically beside the calibration and recomputed under every new calibration.

_/run/acceld/acceld.sock_
	The socket (*socket.path*), owned by root and group *acceld*, mode 0660 under systemd.

_/lib/systemd/system/acceld.service_, _/lib/systemd/system/acceld.socket_
	The systemd units. The service runs as the system user *acceld* with the supplementary groups *i2c*
	and *gpio*, which own _/dev/i2c-\*_ and _/dev/gpiochip\*_.

# ENVIRONMENT

*LISTEN_FDS*, *LISTEN_PID*
	Set by systemd for socket activation: the daemon serves the socket it is given.

*NOTIFY_SOCKET*, *WATCHDOG_USEC*
	Set by systemd: where readiness and status go, and how often the watchdog expects a ping.

# EXAMPLES

On a board with the package installed, the socket starts the daemon:

```
sudo systemctl enable --now acceld.socket
accelctl status
journalctl -u acceld.service -b
```

Without hardware, on the simulated sensor, with the socket and the state in _/tmp_:

```
acceld --simulate --socket /tmp/acceld.sock --state-dir /tmp/acceld-state &
accelctl --socket /tmp/acceld.sock read
```

By hand, without *accelctl*:

```
echo '{"cmd":"read"}' | socat - UNIX-CONNECT:/run/acceld/acceld.sock
```

# SEE ALSO

*accelctl*(1), *acceld.toml*(5), *systemd.socket*(5), *systemd.exec*(5), *i2cdetect*(8), *gpioinfo*(1)

The socket protocol is described in _/usr/share/doc/acceld/PROTOCOL.md_, the set-up on a Raspberry Pi in
_/usr/share/doc/acceld/RASPBERRY\_PI.md_.
