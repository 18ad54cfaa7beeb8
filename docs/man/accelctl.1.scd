accelctl(1)
; SPDX-License-Identifier: MIT

# NAME

accelctl - read, watch and calibrate the ADXL345 tilt sensor served by acceld

# SYNOPSIS

*accelctl* [*--socket* _PATH_] [*--json*] *read*|*watch*|*status*|*calibrate*|*calibration* [_OPTIONS_]

*accelctl* *probe* [*--bus* _DEVICE_] [*--address* _ADDR_] [*--self-test*] [_OPTIONS_]

*accelctl* *fit* *--input* _FILE_ [_OPTIONS_]

*accelctl* *noise* *--input* _FILE_ | *--duration* _SECONDS_ [_OPTIONS_]

*accelctl* *fleet* *--broker* _URL_ [*--prefix* _PATTERN_] [*--json*|*--once*]

# DESCRIPTION

*accelctl* is the client of *acceld*(8). Its daemon commands connect to the daemon's Unix socket, send
one request and print the answer: a human-readable text by default, or with *--json* the daemon's own
JSON objects, one a line, as the protocol defines them. Two commands work without the daemon: *probe*
opens the sensor's I2C bus directly, and *fit* calibrates from a recording file.

# GLOBAL OPTIONS

*--socket* _PATH_
	The daemon's socket. Default: *$ACCELD_SOCKET*, else _/run/acceld/acceld.sock_.

*--json*
	Print the daemon's objects as newline-delimited JSON instead of text. Each daemon command also
	takes *--json* after its name.

*-h*, *--help*
	Print a summary of the commands (or, after a command, of its options) and exit.

# DAEMON COMMANDS

*read* [*--average* _SECONDS_]
	Print the latest calibrated sample: pitch and roll in degrees, acceleration in g and its
	magnitude, the raw counts, and whether a calibration was applied. With *--average* (0.1 to 3600),
	a steady reading instead: the mean pitch, roll and inclination over the next _SECONDS_ of
	samples, each with its standard error (from the samples' own scatter, allowing for the
	correlation between them), and whether the device stayed still; exit status 75 when it did not.

*watch* [*-n* _COUNT_] [*--rate* _HZ_] [*--raw*]
	Stream samples until interrupted (Ctrl-C), or until _COUNT_ samples (*-n*, *--count*). On a
	terminal one line is updated in place; otherwise each sample is a line of sequence number, pitch,
	roll and g on the three axes. *--rate* decimates to _HZ_ samples per second (0 to 3200; 0, the
	default, sends every sample). *--raw* streams uncalibrated g (raw counts divided by the LSB per g).
	When the client reads too slowly the daemon drops whole samples; *watch* says how many at the end.

*watch* *--alarms* [*-n* _COUNT_] [*--json*]
	Print the tilt alarms instead of samples (*[alarm]* in *acceld.toml*(5)): each limit's state
	first, then one line for each raise and clear as it happens, with its time, the angle and the
	limit; until interrupted, or until _COUNT_ raises and clears. *--json* prints the ALARM objects.
	Takes neither *--rate* nor *--raw*. Exits 69 when the daemon has no alarm limit configured.

*status*
	Print the sensor's state, the output and device rates, the range, DEVID, the interrupt source,
	the calibration in force, the clients and the sample, error and drop counters, and each tilt
	alarm limit: its state, a hold in progress and how often it was raised and cleared.

*calibrate* [*--method* _METHOD_] [*--poses* _N_] [*--free* [*--duration* _S_]] [*--dry-run*]
	Run a calibration session on the daemon. In guided mode (the default) the daemon asks for one
	orientation after another, and *accelctl* prints each instruction and a progress bar: hold the
	sensor still in each until it is captured. Without *--poses* the session adapts: after the six
	faces it asks for the orientation that determines the parameters best, prints each parameter's
	standard error against its target, and stops when all meet them (at most *calibration.poses*).
	*--poses* asks for exactly that many orientations (a whole number, 6 to 26). *--free* collects whatever still orientations are made for
	*--duration* seconds (1 to 3600; default *calibration.free_duration_s*). *--method* is *auto*
	(the default, from six poses), *pso*, *pso12* (both from nine: *--method pso --poses 6* is
	refused, exit 64) or *six-position*. *--dry-run* computes the calibration and prints
	it without applying or saving it. Ctrl-C cancels the session on the daemon. Only root and the
	members of the admin group (*socket.admin_group*, by default *acceld-admin*) may calibrate.

	There is no time limit on a pose. After 5 s without a word from the daemon *calibrate* asks it
	for its status; while the daemon answers that its session runs, *calibrate* waits with it (it
	says so once and repeats the instruction). Only a daemon that does not answer within 5 s ends it
	(exit 69).

*level* [*zero* [*--level-surface*|*--reversal*]|*clear*]
	The zero reference (see *docs/LEVEL.md*). Alone, print the reference in force: how and when it was
	made, the mounting offset (or the orientation that reads zero) and, for a reversal, the surface's
	tilt, each with its standard error. *zero* makes one: the present orientation becomes pitch = roll
	= 0 (relative); with *--level-surface* on a surface known to be level, so that the offset is the
	board's mounting offset; with *--reversal* from two placements half a turn apart on the same spot,
	which measures both the mounting offset and the surface's tilt. Keep the device still when asked,
	and turn it when asked; Ctrl-C cancels. *clear* removes the reference. *zero* and *clear* are for
	root and the admin group, like *calibrate*. While a reference applies, pitch and roll are
	relative to it in every sample (*"reference":true*), and the board's own angles follow as
	*frame_pitch*, *frame_roll*, *frame_inclination*.

*calibration* [*show*|*reset*|*export* _FILE_]
	*show* (the default) prints the calibration in force: its file, method, date, the sensor it was
	made on, the residual and the coefficients *K* and *b*. *reset* removes it, and the daemon runs
	uncalibrated. *export* writes it to _FILE_ (*-* for standard output) in the coefficient file format
	that *fit --output* writes.

# OFFLINE COMMANDS

*probe* [_OPTIONS_]
	Open the ADXL345 directly and print its DEVID, its configuration and a few seconds of samples.
	It configures the sensor itself, so stop the daemon first (*systemctl stop acceld.socket
	acceld.service*). It needs read and write access to the bus (group *i2c*, or root).

	*--bus* _DEVICE_
		The I2C bus device (default _/dev/i2c-1_).

	*--address* _ADDR_
		The 7-bit address: *0x53* (the default, ALT ADDRESS low) or *0x1D* (ALT ADDRESS high).

	*--self-test*
		Run the datasheet self-test first and check the output change against its limits.

	*--supply-voltage* _V_
		The sensor's supply voltage, which scales the self-test limits (2.0 to 3.6, the part's
		range; default 3.3).

	*--seconds* _S_
		Seconds of samples to show (default 2, at most 3600).

	*--rate* _HZ_
		Output rate in Hz, 1 to 3200 (default 40).

	*--simulate*
		Use the simulated ADXL345 (still, level) instead of a bus.

	*--json*
		Print one JSON object instead of text.

*fit* *--input* _FILE_ [_OPTIONS_]
	Calibrate from a recording, without the daemon: find the still intervals, fit the calibration
	and print its coefficients and figures.

	*-i*, *--input* _FILE_
		The recording: CSV with a header naming *t,x,y,z* (or *ax,ay,az*; *t* is optional), or
		imu_tk's whitespace-separated *t x y z* columns.

	*-m*, *--method* _METHOD_
		*auto* (the default: PSO, then Levenberg-Marquardt and box alignment), *pso*, *pso12* or
		*six-position*.

	*--units* _UNITS_
		The recording's units: *counts*, *g* or *m/s^2* (default: found from the data).

	*--window* _S_
		The static-detection window and shortest still interval, in seconds (0.05 to 60; default 1).

	*--seed* _N_
		The optimiser's seed; the same seed gives the same result (default 1).

	*-o*, *--output* _FILE_
		Write the coefficient file (JSON, atomically) to _FILE_.

	*--report* _FILE_
		Write an SVG report (|g| distributions, pose residuals) to _FILE_.

	*--compare*
		Run *six-position*, *pso*, *pso12* and *auto* and print a comparison.

	*--json*
		Print one JSON object instead of the summary.

# NOISE COMMAND

*noise* *--input* _FILE_ | *--duration* _SECONDS_ [_OPTIONS_]
	The sensor's noise figures from the overlapping Allan deviation of each axis: white-noise density
	(g/sqrt(Hz), at tau = 1 s), bias instability (the floor) and bias random walk (g/sqrt(s), at tau =
	3 s), each with the range of tau it was read from, beside the datasheet's figures. The device must be
	held still throughout: a recording that moved is refused (exit 65).

	*--input* _FILE_
		A recording in the formats *fit* reads.

	*--duration* _SECONDS_
		Record that long through the daemon instead (10 to 86400 s): every device sample at the
		ADXL345's native rate, unaveraged (the daemon's *RAW* stream), at most 12 million samples;
		*--save* _FILE_ keeps the recording as CSV (whole counts). Each output path (*--save*,
		*--kalibr*, *--report*) is checked before the recording starts; one that cannot be written
		after it is said, and the figures are still printed (exit 73). The record spans the time
		asked for: when the sensor sends nothing for 5 s and the daemon still answers, it waits for
		the sensor, keeps what it has and names the gap in the warnings (exit 0). When the daemon
		stops answering, or on Ctrl-C, the record ends there: what was recorded is saved and analysed,
		and the exit status is 69 (130 when interrupted).

	*--output-rate*
		With *--duration*: record the daemon's averaged output samples (*sensor.rate_hz*) instead
		of the device samples.

	*--json*
		One JSON object: *axes.x|y|z.noise_density*, *.bias_instability*, *.random_walk*, and the
		curve as *allan* pairs.

	*--kalibr* _FILE_
		Write Kalibr's *imu.yaml* (SI units). Never with a noise density of zero: a recording with
		no noise to measure (every sample the same, quantised flat) is refused, and one whose curves
		show no white noise writes no file (exit 65).

	*--report* _FILE_
		Write the log-log Allan plot with the fitted lines (SVG).

	*--units*, *--rate*, *--lsb-per-g*, *--range*, *--ten-bit*
		Describe a recording that does not say it itself.

# FLEET COMMAND

*fleet* *--broker* _URL_ [_OPTIONS_]
	Subscribe to the topics that *acceld-mqtt*(1) publishes on an MQTT broker and show every board:
	its id, whether it is online, pitch, roll, |g|, whether it is calibrated, and the age of its last
	message. The table refreshes every second until interrupted. The fleet view is a program of its
	own, _/usr/libexec/acceld/accelctl-fleet_, which *accelctl* runs in its place with the same
	arguments: only it loads libmosquitto and OpenSSL.

	*--broker* _URL_
		*mqtt://HOST[:PORT]* or *mqtts://HOST[:PORT]*.

	*--prefix* _PATTERN_
		The boards' topic prefixes, *+* for any one level (default *acceld/+*).

	*--once*, *--json*
		Gather for *--wait* seconds (default 2, from 0 to 3600) once the broker has accepted the
		connection, print the table (or a JSON array) once and exit.

	*--connect-timeout* _SECONDS_
		How long the broker may take to accept the connection (default 10, from 0.1 to 3600); then it
		is unreachable (exit status 69), and nothing is printed.

	*--ca-file*, *--cert-file*, *--key-file*, *--username*, *--password-file*
		TLS and authentication at the broker, as for *acceld-mqtt*(1).

	Messages on a board's topics that no bridge sends (a field of the wrong type, text that is not
	JSON, more than 64 KiB) are skipped whole and counted under the table (on standard error with
	*--json*); board ids are cut to 40 columns in the table. Exit status 69 when the broker cannot
	be reached, 77 when it refuses the credentials.

# EXIT STATUS

The codes follow *sysexits.h*:

*0*
	Success.

*64*
	Usage error: a bad option or argument (a numeric option that is not a finite number in its range,
	or not a whole number where one is wanted), or a request the daemon refused as malformed or as
	fewer poses than its method fits from.

*65*
	The data could not support a calibration: the fit refused it, or saving it failed on the daemon.

*66*
	*fit*, *noise*: the path leads to no recording that can be opened (missing, unreadable, a loop of
	symbolic links, a file where a directory should be).

*69*
	Unavailable: the daemon is not running or its socket does not exist, it has no sample yet or the
	sensor is absent, nothing to export; *noise --duration*: the daemon stopped answering before the
	time asked for was up (what was recorded is kept); *probe*: the bus or the sensor cannot be reached.

*73*
	A file could not be written (*calibration export*, *fit --output*, *fit --report*, and
	*noise*'s *--save*, *--kalibr* and *--report*).

*75*
	Try again later: a calibration is already running, or the daemon serves its maximum of clients.

*77*
	Permission denied: the socket (join group *acceld*), or a calibration command outside the admin
	group.

*130*
	Interrupted (Ctrl-C) during *calibrate*, or while waiting for the daemon; *noise --duration* keeps
	and analyses what it recorded before the interrupt.

# ENVIRONMENT

*ACCELD_SOCKET*
	The socket to connect to when *--socket* is not given.

# FILES

_/run/acceld/acceld.sock_
	The daemon's socket; group *acceld* may connect.

_/usr/libexec/acceld/accelctl-fleet_
	The fleet view, which *accelctl fleet* runs (one beside *accelctl* comes first, as in a build
	tree).

# EXAMPLES

The latest sample, then ten samples at 5 Hz as JSON:

```
accelctl read
accelctl watch -n 10 --rate 5 --json
```

A guided calibration of 12 orientations, then the result:

```
accelctl calibrate --poses 12
accelctl calibration show
```

Check the wiring before the daemon runs:

```
accelctl probe --bus /dev/i2c-1 --address 0x53 --self-test
```

Calibrate from a recording and keep the coefficients:

```
accelctl fit --input recording.csv --output coefficients.json --report fit.svg
```

Wait for a tilt alarm and run a command at each raise:

```
accelctl watch --alarms --json | jq -c 'select(.change and .state == "raised")'
```

The pitch of every sample, with *jq*(1):

```
accelctl watch --json | jq .pitch
```

# SEE ALSO

*acceld*(8), *acceld.toml*(5), *acceld-mqtt*(1), *i2cdetect*(8)

The socket protocol: _/usr/share/doc/acceld/PROTOCOL.md_.
