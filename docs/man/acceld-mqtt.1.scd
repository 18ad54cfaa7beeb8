acceld-mqtt(1)
; SPDX-License-Identifier: MIT

# NAME

acceld-mqtt - publish acceld's calibrated tilt to an MQTT broker

# SYNOPSIS

*acceld-mqtt* [*--config* _FILE_] [*--broker* _URL_] [_OPTIONS_]

# DESCRIPTION

*acceld-mqtt* is a client of *acceld*(8)'s socket that publishes the board's tilt to an MQTT broker
(mosquitto, EMQX, VerneMQ, HiveMQ, ...), so that Home Assistant, Node-RED, Telegraf or *accelctl fleet*
see every board in one place. acceld itself never touches the network; only this program does.

It publishes, under a prefix (default _acceld/<client-id>_):

*<prefix>/tilt*
	JSON: _pitch_, _roll_, _inclination_ (degrees), _g_ (3 axes, in g), _g_norm_ (|g|), _calibrated_, _seq_ and _time_ of
	the newest sample, _samples_ (how many), _reference_ (true while a zero reference applies: _g_ and the
	angles are then relative to it, as in acceld's SAMPLE). At *--rate*, each message is the
	*mean* of the samples since the previous one, never a backlog. Not retained.

*<prefix>/availability*
	_online_ (retained) while connected to both acceld and the broker and acceld's samples arrive;
	_offline_ (retained) when acceld is away or sends no sample for 3 s, on a clean stop, and as the MQTT will, which the broker publishes when the board vanishes
	(1.5 keep-alives after its last packet).

*<prefix>/alarm*
	JSON, retained, at each change of acceld's tilt alarms (its *[alarm]* limits): _state_ (_raised_ while
	any limit is, _unknown_, or _clear_), _raised_ (their names) and each limit's angle, threshold, state,
	value and time.

*<prefix>/status*
	JSON, retained, on every change and every *status_interval_s*: acceld and sensor state, rates,
	calibration summary and the bridge's counters (messages published, _dropped_queue_, _lost_in_flight_,
	reconnections).

With *--homeassistant*, retained discovery configs under
_homeassistant/sensor/<client-id>/{pitch,roll,inclination,g_norm}/config_ and
_homeassistant/binary_sensor/<client-id>/{calibrated,tilt_alarm}/config_, so that the board appears in Home Assistant
by itself.

Both connections are kept up with a jittered, doubling backoff. While the broker is away or slow, tilt
messages wait in a bounded queue (*queue_limit*); when it is full the oldest are dropped and counted. On
every (re)connection the retained topics are published again.

# OPTIONS

Every option is also a key of the settings file (the key in parentheses); a flag overrides the file.

*-c, --config* _FILE_
	Settings file (TOML). Default _/etc/acceld/mqtt.toml_; a missing default file is not an error.

*--socket* _PATH_ (socket)
	acceld's socket. Default _/run/acceld/acceld.sock_.

*--broker* _URL_ (broker)
	_mqtt://HOST[:PORT]_ (default port 1883) or _mqtts://HOST[:PORT]_ (TLS, default port 8883).
	Default _mqtt://localhost:1883_.

*--client-id* _ID_ (client_id)
	MQTT client id and the board's name: at most 128 bytes of UTF-8, without / + #, spaces or control
	characters. Default: the host name. Two boards with one id take the connection from each other;
	the bridge says "client id in use?" and backs off.

*--prefix* _TOPIC_ (prefix)
	Topic prefix. Default _acceld/<client-id>_. At most 256 bytes of UTF-8; not starting with _$_.

*--rate* _HZ_ (rate_hz)
	Tilt messages per second. Default 1. Above acceld's rate every sample is published.

*--qos* _0|1_ (qos)
	QoS of the tilt messages. Default 0. Availability, status and discovery are always QoS 1.

*--ca-file*, *--cert-file*, *--key-file* _FILE_ (ca_file, cert_file, key_file)
	TLS: the CA that verifies the broker (default: the system's store), and a client certificate and
	its key.

*--username* _NAME_ (username), *--password-file* _FILE_ (password_file)
	Credentials. The password is the first line of the file, never in the settings file.

*--homeassistant* [_true|false_] (homeassistant), *--discovery-prefix* _TOPIC_ (discovery_prefix)
	Home Assistant discovery; default off, prefix _homeassistant_.

*--keepalive* _S_ (keepalive_s)
	MQTT keep-alive, 5..65535 s. Default 30.

*--queue-limit* _N_ (queue_limit)
	Tilt messages kept while the broker is away. Default 600.

*--status-interval* _S_ (status_interval_s)
	Seconds between status messages. Default 60.

*--reconnect-min*, *--reconnect-max* _S_ (reconnect_min_s, reconnect_max_s)
	Reconnection delays. Default 1 and 30.

*--log-level* _LEVEL_ (log_level)
	_error_, _warning_, _notice_, _info_ (default) or _debug_. Lines carry sd-daemon priority prefixes.

# EXIT STATUS

*0*
	Stopped by SIGTERM or SIGINT (after publishing _offline_).

*64*
	Bad command-line flags.

*78*
	A bad setting, or a fault that retrying does not mend: the broker refused the user name or
	password, refused the client id, or a certificate did not verify (any other TLS failure, such as a
	broker closing during the handshake, is retried). The unit does not restart on it
	(_RestartPreventExitStatus=64 78_).

# FILES

_/etc/acceld/mqtt.toml_
	Settings. The unit *acceld-mqtt.service* starts only once this file exists; an example is
	_/usr/share/doc/acceld/examples/mqtt.toml_.

# EXAMPLES

Send the board's tilt to a broker, twice a second, with Home Assistant discovery:

	acceld-mqtt --broker mqtt://broker.lan --rate 2 --homeassistant

Watch the fleet:

	accelctl fleet --broker mqtt://broker.lan

# SEE ALSO

*acceld*(8), *accelctl*(1), *mosquitto*(8), _/usr/share/doc/acceld/MQTT.md_
