acceld.toml(5)
; SPDX-License-Identifier: MIT

# NAME

acceld.toml - configuration of the acceld tilt sensor daemon

# SYNOPSIS

_/etc/acceld/acceld.toml_

# DESCRIPTION

*acceld*(8) reads its configuration from a TOML file, _/etc/acceld/acceld.toml_ unless *--config* names
another. Every key is optional and has the default shown below; the installed file lists them all, with
comments. Unknown tables and keys and impossible values stop the daemon with a message that names the
file, the line and the key. The command-line options *--socket*, *--state-dir* and *--log-level*
override *socket.path*, *daemon.state_dir* and *daemon.log_level*.

The daemon reads the file when it starts: after a change, *systemctl restart acceld.service*.

# [sensor]

*backend* = "i2c-dev"
	How the sensor is read. "i2c-dev": acceld drives the ADXL345 itself through _/dev/i2c-N_ (its
	FIFO, interrupt and register checks); the part must be free of any kernel driver. "iio": any
	accelerometer a kernel driver owns (adxl345, mma8452, bmc150, lis3dh and others), through its
	Industrial I/O device, by polling its raw attributes on a timer or, where it has a buffer and a
	trigger, reading its buffer with the kernel's timestamps; *bus*, *address*, *range_g*,
	*full_resolution* and *[interrupt]* are then not used. When a kernel driver owns the part, the
	i2c-dev backend's error says so and gives the two lines for "iio". See _IIO.md_ in
	_/usr/share/doc/acceld/_.

*iio_device* = ""
	With backend "iio", the device: its IIO name ("adxl345", as in
	_/sys/bus/iio/devices/iio:device\*/name_), "iio:deviceN", or its sysfs directory. Required with
	"iio". A device not found is reported as absent, naming the accelerometers found, and looked for
	again every half second. The device's rate (*sampling_frequency*) is set from *rate_hz* by the
	rule below, from the rates the driver lists; *accelctl status* gives the value in force and the
	reason when the driver refused it. A calibration belongs to the device's IIO name, bus, address
	and scale (*in_accel_scale*).

*bus* = "/dev/i2c-1"
	The I2C bus the ADXL345 is on. A bus or sensor missing at start is reported as absent in
	*accelctl status* and probed again every half second; the daemon keeps serving.

*address* = 0x53
	The 7-bit I2C address: 0x53 with ALT ADDRESS low, 0x1D with it high (0x03 to 0x77).

*range_g* = 2
	The measurement range in g: 2, 4, 8 or 16.

*full_resolution* = true
	Full resolution keeps 3.9 mg/LSB (256 LSB/g) in every range; false gives 10-bit output.

*rate_hz* = 40
	Output samples per second, 1 to 3200. The device runs at a native rate that is a multiple of it,
	and the daemon averages blocks of device samples (40 Hz: 200 Hz, 5 samples averaged). With
	backend "iio" the same rule picks the device's rate from the driver's list (the smallest listed
	N x *rate_hz*, N up to 8, else the smallest listed rate of at least twice *rate_hz*, else the
	fastest), and sysfs polling averages as many polls as the device makes samples in an output period.

*ring_capacity* = 4096
	Samples kept between the sampler and the clients (64 to 4194304).

*mount_matrix* = "1, 0, 0; 0, 1, 0; 0, 0, 1"
	How the sensor is mounted, in the kernel IIO format "x1, y1, z1; x2, y2, z2; x3, y3, z3": device
	frame = M x sensor frame, applied after the calibration. It must be a signed permutation (each
	sensor axis used once) or a rotation.

*gravity* = 9.80665
	Local gravity in m/s^2 for the *ms2* field of samples (between 9.7 and 9.9).

*realtime_priority* = 10
	The SCHED_FIFO priority (1 to 99) of the event loop, which services the sensor and sends the
	samples; 0 keeps normal scheduling. It is used only when the FIFO holds less than 100 ms beyond
	the watermark (above 200 Hz, and at rates that need a faster native rate). It needs CAP_SYS_NICE
	or an RLIMIT_RTPRIO this high (*acceld.service* sets *LimitRTPRIO=10*); without either the daemon
	says so and samples with normal scheduling.

# [interrupt]

*chip* = ""
	The gpiochip the ADXL345's interrupt pin is wired to: a path ("/dev/gpiochip4"), a name
	("gpiochip4") or a label ("pinctrl-rp1", "pinctrl-bcm2711"). Prefer the label: chip numbers
	change between boards and kernels.

*line* = ""
	The line on that chip: an offset ("17") or a name ("GPIO17"). Set both *chip* and *line*, or
	neither: with both empty no pin is wired and the FIFO is polled on a timer.

*pin* = 1
	Which ADXL345 pin the line is connected to: 1 (INT1) or 2 (INT2).

# [socket]

*path* = "/run/acceld/acceld.sock"
	Where clients connect; at most 107 bytes. Ignored when systemd passes the socket
	(*acceld.socket*).

*group* = ""
	The group given to the socket the daemon creates; empty leaves it as created.

*mode* = "0660"
	The permissions of that socket, as an octal string.

*admin_group* = "acceld-admin"
	Root and the members of this group (created by the package) may calibrate, cancel a
	calibration, reset it and inject faults. A group that does not exist means root only. ""
	lets anyone who can connect do so: for a deliberate single-user setup only.

*max_clients* = 64
	Clients at once (1 to 4096); past it a client gets an *ERROR* *too_many_clients* and is
	disconnected.

*admin_reserve* = 4
	Of the *max_clients* slots, how many only root and the members of *admin_group* may take (0 to
	*max_clients* - 1), so that one user holding every other slot cannot lock them out.

*idle_timeout_s* = 300
	A client that neither watches nor owns the calibration and sends nothing for this long is
	disconnected (1 to 86400 s; 0: never).

*max_line_bytes* = 4096
	The longest request line accepted (256 to 1048576 bytes).

*client_queue_bytes* = 262144
	Output buffered per client (4096 to 67108864 bytes). A client that does not read loses whole
	messages once this is full; its next sample says how many in *dropped*.

*max_native_watchers* = 4
	Clients that may watch every device sample at the native rate at once (*watch* with
	*native*, the *RAW* stream that *accelctl noise --duration* records), 0 to 64; past it a
	client gets an *ERROR* *busy*. 0 refuses every native watch (*ERROR* *unavailable*).

# [daemon]

*state_dir* = "/var/lib/acceld"
	The directory holding _calibration.json_; an absolute path.

*log_level* = "info"
	*error*, *warning*, *notice*, *info* or *debug*.

# [calibration]

*poses* = 12
	The most orientations a guided session asks for (6 to 26): the six faces first, then each time the
	edge or corner that shrinks the parameters' covariance most, until every standard error meets its
	target (bias 1 mg, scale 0.1 %, cross terms 1 mrad; at least ten poses). A request with *poses*
	(*accelctl calibrate --poses* _N_) asks for exactly _N_: the faces, then edges, then corners.
	With *method* *pso* or *pso12* it must be at least 9, the poses their nine parameters need; a
	request for fewer is refused before anything is captured. A session has no time limit: it waits
	for each pose as long as it takes.

*capture_s* = 2.5
	Seconds of still data captured in each orientation (0.2 to 60).

*still_window_s* = 0.5, *still_threshold_g* = 0.01
	Stillness: the standard deviation of every axis over *still_window_s* seconds (0.1 to 10) stays
	under *still_threshold_g*. The zero reference's sessions and steady readings use the same test.

*min_separation_deg* = 20.0
	A pose closer than this to an earlier one is rejected (degrees, 0 to 90).

*pose_tolerance_deg* = 30.0
	How close to a requested orientation a pose must be to count for it (degrees, 0 to 90).

*free_duration_s* = 60.0
	How long a free session (*accelctl calibrate --free*) collects when no *--duration* is given.

*method* = "auto"
	The fit: *auto*, *pso*, *pso12* or *six-position*. *auto* fits from six poses, *pso* and *pso12*
	from nine (*poses* above).

*seed* = 1
	The optimiser's seed (not negative).

# [simulation]

Used only with *acceld --simulate* or *--replay*.

*seed* = 1
	The simulated sensor's seed: its errors and noise.

*move_s* = 1.0
	How long the simulated device takes to turn to each orientation a calibration asks for, and to
	turn half a turn for a reversal zero (seconds, up to 30).

*mount_pitch_deg* = 0, *mount_roll_deg* = 0, *surface_pitch_deg* = 0, *surface_roll_deg* = 0, *yaw_deg* = 0
	The *level* scenario's placement, a known truth for the zero reference: the board mounted off
	square by the pitch and roll it reads on a level surface, the device standing on a surface tilted
	by the pitch and roll a perfect instrument reads there, turned by *yaw_deg* about the surface's
	normal (degrees; -45 to 45, yaw -360 to 360).

# [level]

The zero reference (*accelctl level zero*; see *docs/LEVEL.md*).

*capture_s* = 10
	Seconds of still samples captured in each placement (0.5 to 600). At the datasheet's noise and
	40 Hz a placement of 10 s puts about 0.005 degrees of standard error on each angle.

*max_surface_tilt_deg* = 5
	The reversal refuses a second placement more than twice this far from the first (degrees, 0 to
	45): the device was flipped, tipped onto another face, or moved to another surface.

# [alarm]

Tilt alarms on the angles every SAMPLE reports (relative to the zero reference when one applies). No limit
is set by default; set the ones to watch. A limit is raised once its angle has been beyond it, every
sample, for *hold_s*, and cleared once the angle has been back inside it by *hysteresis_deg*, every
sample, for *clear_hold_s*. A gap in the samples, a saturated sample and a new calibration end the holds
in progress and keep the states. *accelctl watch --alarms* prints each change, *accelctl status* each
limit's state; each change is logged once. See docs/LEVEL.md.

*pitch_min*, *pitch_max* (unset)
	Raised while the pitch is below *pitch_min* / above *pitch_max* (degrees, each between -90 and
	90; *pitch_min* below *pitch_max*).

*roll_min*, *roll_max* (unset)
	The same for the roll (degrees, each between -180 and 180).

*inclination_max* (unset)
	Raised while the inclination, the z axis' angle from vertical in any direction, is above it
	(degrees, 0 to 180).

*hysteresis_deg* = 0.5
	How far back inside a raised limit the angle must come before it clears (degrees, 0 to 10). A
	limit must leave room to clear inside its angle's range.

*hold_s* = 2.0
	Seconds beyond a limit, every sample, before it is raised (0 to 3600; 0: at the first sample
	beyond).

*clear_hold_s* = *hold_s*
	Seconds back inside by the hysteresis, every sample, before a raised limit clears (0 to 3600).

# EXAMPLES

A Raspberry Pi 4 with the sensor at 0x53 on bus 1 and INT1 wired to GPIO17:

```
[sensor]
bus = "/dev/i2c-1"
address = 0x53
rate_hz = 100

[interrupt]
chip = "pinctrl-bcm2711"
line = "GPIO17"
pin = 1
```

A cabinet that must not lean more than 5 degrees, seen for 10 s before it is raised:

```
[alarm]
inclination_max = 5.0
hold_s = 10.0
```

A board mounted upside down (x and z reversed) that only group *wheel* may calibrate:

```
[sensor]
mount_matrix = "-1, 0, 0; 0, 1, 0; 0, 0, -1"

[socket]
admin_group = "wheel"
```

# FILES

_/etc/acceld/acceld.toml_
	The configuration; a conffile of the package, so upgrades keep local changes.

# SEE ALSO

*acceld*(8), *accelctl*(1), *gpioinfo*(1)

TOML: https://toml.io/
