// SPDX-License-Identifier: MIT
/* sensor_player: plays an ADXL345 in i2c-stub's register file for the real-kernel test, so that acceld
 * meets something that behaves like a sensor: noisy samples that follow scripted poses, a FIFO count
 * and INT_SOURCE as at a watermark interrupt, and an INT1 edge through a gpio-sim line's pull file,
 * all paced by the native rate.
 *
 * usage: sensor_player --bus /dev/i2c-N --rate NATIVE_HZ --watermark W --pull PULL_FILE
 *                      [--averaging N] [--address 0x53] [--seed N] [--noise LSB] [--control FIFO]
 *                      [--status FILE]
 *                      [X Y Z HOLD [RAMP]]...
 * A pose is X Y Z in counts (256 per g, full resolution), held HOLD seconds after a RAMP-second move
 * from the previous one. Poses come from the command line, then from the control file (one a line,
 * typically a named pipe the test writes to); once they are played the last one is held until SIGTERM.
 * The status file is rewritten four times a second: "samples edges queued late".
 *
 * i2c-stub is a static register file: reading the FIFO never drains it, and every entry of a batch
 * reads as the one sample the registers hold, so the player writes one sample a batch, just before
 * the batch's edge. acceld reads FIFO_STATUS again while it still shows the watermark (a real FIFO
 * then shows what arrived since), so at the watermark it would take each entry up to four times.
 * The player therefore shows fewer entries than the watermark and raises an edge each time that
 * many samples have passed: acceld takes each batch once, at the native rate.
 *
 * acceld averages blocks of N device samples, so each output is one played sample or a mix of two in
 * fixed proportions. Outputs of both kinds make sparse fractional values beside repeated whole ones,
 * which the calibration's pile-up check takes for clipping. So the batch is a whole number of blocks
 * where one fits below the watermark (every output one sample), and otherwise W - 1 entries, fewer
 * than a block (every output a mix): 4 at the 40 Hz plan (200 Hz native, blocks of 5, watermark 5).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* ADXL345 registers (datasheet names). */
enum { INT_SOURCE = 0x30, DATAX0 = 0x32, FIFO_STATUS = 0x39 };
enum { INT_DATA_READY = 0x80, INT_WATERMARK = 0x02 };

#define MAX_POSES 256

struct pose {
    double v[3];
    double hold_s;
    double ramp_s;
    int64_t arrived_ns; /* a pose that comes after the last one ran out starts when it comes */
};

static volatile sig_atomic_t stop;
static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static void die(const char *what)
{
    fprintf(stderr, "sensor_player: %s: %s\n", what, strerror(errno));
    exit(1);
}

static int smbus_write(int fd, uint8_t reg, int size, union i2c_smbus_data *data)
{
    struct i2c_smbus_ioctl_data request = { I2C_SMBUS_WRITE, reg, size, data };
    return ioctl(fd, I2C_SMBUS, &request);
}

static int write_byte(int fd, uint8_t reg, uint8_t value)
{
    union i2c_smbus_data data = { .byte = value };
    return smbus_write(fd, reg, I2C_SMBUS_BYTE_DATA, &data);
}

/* One I2C block write: i2c-core holds the adapter lock for the transfer, so acceld's 6-byte burst
 * never sees half of one sample and half of the next (x = -1 -> 0 would read as 255). Byte writes
 * where the adapter lacks it. */
static int block_writes = 1;
static int write_sample(int fd, const int16_t counts[3])
{
    uint8_t bytes[6];
    for (int axis = 0; axis < 3; ++axis) {
        bytes[2 * axis] = (uint8_t)((uint16_t)counts[axis] & 0xff);
        bytes[2 * axis + 1] = (uint8_t)((uint16_t)counts[axis] >> 8);
    }
    if (block_writes) {
        union i2c_smbus_data data;
        data.block[0] = sizeof bytes;
        memcpy(&data.block[1], bytes, sizeof bytes);
        return smbus_write(fd, DATAX0, I2C_SMBUS_I2C_BLOCK_DATA, &data);
    }
    for (int i = 0; i < 6; ++i)
        if (write_byte(fd, (uint8_t)(DATAX0 + i), bytes[i]) < 0)
            return -1;
    return 0;
}

/* xorshift64* and Box-Muller: seeded, so a run's noise can be replayed. */
static uint64_t rng_state;
static double uniform01(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return ((double)((rng_state * 2685821657736338717ULL) >> 11) + 0.5) / 9007199254740992.0;
}
static double gaussian(void)
{
    return sqrt(-2.0 * log(uniform01())) * cos(2.0 * M_PI * uniform01());
}

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static struct pose poses[MAX_POSES];
static int pose_count;

static int parse_pose(const char *line, struct pose *out)
{
    out->ramp_s = 0;
    int n = sscanf(line, "%lf %lf %lf %lf %lf", &out->v[0], &out->v[1], &out->v[2], &out->hold_s,
                   &out->ramp_s);
    return n >= 4 && out->hold_s >= 0 && out->ramp_s >= 0;
}

static int64_t now_ns(void);
static void add_pose(const struct pose *p)
{
    if (pose_count == MAX_POSES) {
        fprintf(stderr, "sensor_player: more than %d poses, ignoring the rest\n", MAX_POSES);
        return;
    }
    poses[pose_count] = *p;
    poses[pose_count++].arrived_ns = now_ns();
}

/* Takes whole lines from the control file as they come; a partial line waits for its end. */
static char control_buffer[4096];
static size_t control_used;
static void read_control(int fd)
{
    for (;;) {
        ssize_t n = read(fd, control_buffer + control_used, sizeof control_buffer - 1 - control_used);
        if (n <= 0)
            break;
        control_used += (size_t)n;
        control_buffer[control_used] = '\0';
        char *start = control_buffer, *end;
        while ((end = strchr(start, '\n')) != NULL) {
            *end = '\0';
            struct pose p;
            if (*start != '#' && *start != '\0') {
                if (parse_pose(start, &p))
                    add_pose(&p);
                else
                    fprintf(stderr, "sensor_player: not a pose: '%s'\n", start);
            }
            start = end + 1;
        }
        control_used = strlen(start);
        memmove(control_buffer, start, control_used);
        if (control_used == sizeof control_buffer - 1)
            control_used = 0; /* a line that long is no pose */
    }
}

static void write_status(const char *path, uint64_t samples, uint64_t edges, int queued, uint64_t late)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f)
        return;
    fprintf(f, "%llu %llu %d %llu\n", (unsigned long long)samples, (unsigned long long)edges, queued,
            (unsigned long long)late);
    if (fclose(f) == 0)
        rename(tmp, path);
}

int main(int argc, char **argv)
{
    const char *bus = NULL, *pull_path = NULL, *control_path = NULL, *status_path = NULL;
    long address = 0x53, watermark = 0;
    double rate_hz = 0, noise = 1.0, averaging = 1;
    unsigned long long seed = 345;
    static const struct option options[] = {
        { "bus", required_argument, 0, 'b' },     { "address", required_argument, 0, 'a' },
        { "rate", required_argument, 0, 'r' },    { "watermark", required_argument, 0, 'w' },
        { "pull", required_argument, 0, 'p' },    { "seed", required_argument, 0, 's' },
        { "noise", required_argument, 0, 'n' },   { "control", required_argument, 0, 'c' },
        { "status", required_argument, 0, 'S' },  { "averaging", required_argument, 0, 'A' },
        { 0, 0, 0, 0 },
    };
    int opt;
    while ((opt = getopt_long(argc, argv, "", options, NULL)) != -1) {
        switch (opt) {
        case 'b': bus = optarg; break;
        case 'a': address = strtol(optarg, NULL, 0); break;
        case 'r': rate_hz = strtod(optarg, NULL); break;
        case 'w': watermark = strtol(optarg, NULL, 0); break;
        case 'p': pull_path = optarg; break;
        case 's': seed = strtoull(optarg, NULL, 0); break;
        case 'n': noise = strtod(optarg, NULL); break;
        case 'c': control_path = optarg; break;
        case 'S': status_path = optarg; break;
        case 'A': averaging = strtod(optarg, NULL); break;
        default: return 2;
        }
    }
    if (!bus || !pull_path || rate_hz <= 0 || rate_hz > 3200 || watermark < 1 || watermark > 31) {
        fprintf(stderr, "usage: sensor_player --bus /dev/i2c-N --rate HZ --watermark 1..31 --pull FILE "
                        "[--averaging N] [--address A] [--seed N] [--noise LSB] [--control FILE] "
                        "[--status FILE] "
                        "[X Y Z HOLD [RAMP]]...\n");
        return 2;
    }
    for (int i = optind; i < argc; i += 5) {
        char line[512];
        snprintf(line, sizeof line, "%s %s %s %s %s", argv[i], i + 1 < argc ? argv[i + 1] : "",
                 i + 2 < argc ? argv[i + 2] : "", i + 3 < argc ? argv[i + 3] : "",
                 i + 4 < argc ? argv[i + 4] : "");
        struct pose p;
        if (!parse_pose(line, &p)) {
            fprintf(stderr, "sensor_player: not a pose: '%s' (X Y Z HOLD RAMP)\n", line);
            return 2;
        }
        add_pose(&p);
    }
    if (pose_count == 0) {
        struct pose flat = { .v = { 0, 0, 256 } }; /* at rest, z up */
        add_pose(&flat);
    }
    rng_state = seed * 0x9E3779B97F4A7C15ULL + 1;

    int i2c = open(bus, O_RDWR | O_CLOEXEC);
    if (i2c < 0)
        die(bus);
    if (ioctl(i2c, I2C_SLAVE, address) < 0)
        die("I2C_SLAVE");
    unsigned long funcs = 0;
    if (ioctl(i2c, I2C_FUNCS, &funcs) < 0)
        die("I2C_FUNCS");
    block_writes = (funcs & I2C_FUNC_SMBUS_WRITE_I2C_BLOCK) != 0;
    int pull = open(pull_path, O_WRONLY | O_CLOEXEC);
    if (pull < 0)
        die(pull_path);
    int control = -1;
    if (control_path) {
        /* Opened for writing too, so that a named pipe never reads as closed between writers. */
        control = open(control_path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
        if (control < 0)
            die(control_path);
    }
    struct sigaction sa = { 0 };
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);

    int per_edge = watermark > 1 ? (int)watermark - 1 : 1;
    const long block = lround(averaging);
    if (fabs(averaging - (double)block) < 1e-9 && block >= 1 && block <= per_edge)
        per_edge = (int)(block * (per_edge / block));
    const double period_ns = 1e9 / rate_hz;
    if (write_byte(i2c, FIFO_STATUS, (uint8_t)per_edge) < 0 ||
        write_byte(i2c, INT_SOURCE, INT_DATA_READY | INT_WATERMARK) < 0)
        die("writing FIFO_STATUS and INT_SOURCE");
    fprintf(stderr, "sensor_player: %s 0x%02lx at %g Hz, FIFO_STATUS %d, an edge every %d samples "
                    "(watermark %ld, blocks of %g), %s writes, noise %g LSB, seed %llu\n",
            bus, address, rate_hz, per_edge, per_edge, watermark, averaging,
            block_writes ? "block" : "byte", noise, seed);

    /* A sensor keeps its own clock: the player should not wait behind the daemon it plays to (under
     * TCG a wake-up can be late by several periods). Without the privilege it runs late now and then. */
    struct sched_param priority = { .sched_priority = 10 };
    const int realtime = sched_setscheduler(0, SCHED_FIFO, &priority) == 0;
    if (!realtime)
        fprintf(stderr, "sensor_player: no real-time priority (%s)\n", strerror(errno));

    const int16_t resting[3] = { (int16_t)lround(poses[0].v[0]), (int16_t)lround(poses[0].v[1]),
                                 (int16_t)lround(poses[0].v[2]) };
    if (write_sample(i2c, resting) < 0)
        die("writing DATAX0..DATAZ1");

    const int64_t t0 = now_ns();
    uint64_t tick = 0, samples = 0, edges = 0, late = 0;
    int64_t next_status = t0;
    int line_high = 0, current = 0;
    double from[3] = { poses[0].v[0], poses[0].v[1], poses[0].v[2] };
    int64_t segment_start = t0;
    while (!stop) {
        const int64_t due = t0 + (int64_t)((double)(tick + 1) * period_ns);
        struct timespec ts = { (time_t)(due / 1000000000), (long)(due % 1000000000) };
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR && !stop)
            ;
        if (stop)
            break;
        const int64_t now = now_ns();
        /* Ticks the player slept through are samples the device took meanwhile: count them. */
        const uint64_t reached = (uint64_t)((double)(now - t0) / period_ns);
        const uint64_t advance = reached > tick ? reached - tick : 1;
        if (advance > 1)
            ++late;
        tick += advance;

        if (control >= 0)
            read_control(control);
        const uint64_t before = samples / (uint64_t)per_edge;
        samples += advance;
        if (line_high) {
            if (pwrite(pull, "pull-down", 9, 0) < 0)
                die("pull-down");
            line_high = 0;
        }
        /* The registers take the batch's sample when the batch is complete, just before its edge:
         * acceld reads every entry of a batch as that one sample, and a write in the middle of its
         * burst would mix two samples into one output. */
        if (samples / (uint64_t)per_edge != before) {
            /* The pose at this time: ramp from the previous pose, then hold; then the next pose. */
            double t = (double)(now - segment_start) / 1e9;
            while (current + 1 < pose_count && t >= poses[current].ramp_s + poses[current].hold_s) {
                for (int axis = 0; axis < 3; ++axis)
                    from[axis] = poses[current].v[axis];
                segment_start += (int64_t)((poses[current].ramp_s + poses[current].hold_s) * 1e9);
                ++current;
                if (segment_start < poses[current].arrived_ns)
                    segment_start = poses[current].arrived_ns;
                t = (double)(now - segment_start) / 1e9;
            }
            const struct pose *p = &poses[current];
            const double f = p->ramp_s > 0 && t < p->ramp_s ? t / p->ramp_s : 1.0;
            double v[3], norm = 0, from_norm = 0, to_norm = 0;
            for (int axis = 0; axis < 3; ++axis) {
                v[axis] = from[axis] + f * (p->v[axis] - from[axis]);
                norm += v[axis] * v[axis];
                from_norm += from[axis] * from[axis];
                to_norm += p->v[axis] * p->v[axis];
            }
            /* Turning keeps |g|: scale the straight-line path back to the length between the poses'. */
            const double length = sqrt(from_norm) + f * (sqrt(to_norm) - sqrt(from_norm));
            const double scale = norm > 1.0 ? length / sqrt(norm) : 1.0;
            int16_t counts[3];
            for (int axis = 0; axis < 3; ++axis) {
                double value = round(v[axis] * scale + noise * gaussian());
                counts[axis] = (int16_t)(value > 32767 ? 32767 : value < -32768 ? -32768 : value);
            }
            if (write_sample(i2c, counts) < 0)
                die("writing DATAX0..DATAZ1");

            /* INT1 goes high at the watermark; it falls one sample later, as acceld has read by then. */
            if (write_byte(i2c, FIFO_STATUS, (uint8_t)per_edge) < 0 ||
                write_byte(i2c, INT_SOURCE, INT_DATA_READY | INT_WATERMARK) < 0)
                die("writing FIFO_STATUS and INT_SOURCE");
            if (pwrite(pull, "pull-up", 7, 0) < 0)
                die("pull-up");
            line_high = 1;
            ++edges;
        }
        if (status_path && now >= next_status) {
            write_status(status_path, samples, edges, pose_count - 1 - current, late);
            next_status = now + 250000000;
        }
    }
    if (line_high && pwrite(pull, "pull-down", 9, 0) < 0)
        die("pull-down");
    if (status_path)
        write_status(status_path, samples, edges, pose_count - 1 - current, late);
    fprintf(stderr, "sensor_player: %llu samples, %llu edges in %.1f s, %llu late wake-ups\n",
            (unsigned long long)samples, (unsigned long long)edges, (double)(now_ns() - t0) / 1e9,
            (unsigned long long)late);
    return 0;
}
