// SPDX-License-Identifier: MIT
/* iio_player: plays an accelerometer in a register file for the real-kernel test of the iio backend,
 * under the kernel driver that owns it (so through I2C_SLAVE_FORCE): the pose asked for, with a count or
 * two of noise so that the data never looks stuck, in the data registers of one of two parts.
 *
 * usage: iio_player --bus /dev/i2c-N --address A --layout adxl345|mma8452 [--rate HZ] [--seed N]
 *                   [--control FIFO] X Y Z
 * X Y Z is the first pose in counts; each line "X Y Z" read from the control file (a named pipe the test
 * writes to) is the next, held until another comes or SIGTERM.
 *
 * adxl345: DATAX0..DATAZ1 at 0x32, little endian. The adxl345 driver reads each axis as two byte reads
 * (QEMU's SMBus, where the test runs it, is used without I2C block reads), so a sample must never be half
 * old and half new: a pose is written whole once, and the noise after it changes only the low bytes, by
 * 0 to +2 counts, which never carries into the high byte.
 * mma8452: OUT_X_MSB..OUT_Z_LSB at 0x01, big endian, 12 bits left-justified, and STATUS (0x00) with
 * ZYXDR and the axes' data-ready bits set (the driver waits for them); one I2C block write per sample,
 * which the driver's 6-byte block read never splits (i2c-stub).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

enum { ADXL345_DATAX0 = 0x32, MMA8452_STATUS = 0x00, MMA8452_OUT_X_MSB = 0x01 };
enum { MMA8452_STATUS_READY = 0x0f };

static volatile sig_atomic_t stop;
static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static void die(const char *what)
{
    fprintf(stderr, "iio_player: %s: %s\n", what, strerror(errno));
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

static uint64_t rng_state = 345;
static int noise_0_to_2(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (int)(((rng_state * 2685821657736338717ULL) >> 33) % 3);
}

static int is_mma8452;

/* A pose: every byte (adxl345) or the whole block (mma8452). */
static int write_pose(int fd, const int pose[3], const int noise[3])
{
    if (is_mma8452) {
        union i2c_smbus_data data;
        data.block[0] = 6;
        for (int a = 0; a < 3; ++a) {
            const uint16_t word = (uint16_t)((uint16_t)(pose[a] + noise[a]) << 4);
            data.block[1 + 2 * a] = (uint8_t)(word >> 8);
            data.block[2 + 2 * a] = (uint8_t)(word & 0xff);
        }
        return smbus_write(fd, MMA8452_OUT_X_MSB, I2C_SMBUS_I2C_BLOCK_DATA, &data);
    }
    for (int a = 0; a < 3; ++a) {
        const uint16_t v = (uint16_t)(pose[a] + noise[a]);
        if (write_byte(fd, (uint8_t)(ADXL345_DATAX0 + 2 * a), (uint8_t)(v & 0xff)) < 0 ||
            write_byte(fd, (uint8_t)(ADXL345_DATAX0 + 2 * a + 1), (uint8_t)(v >> 8)) < 0)
            return -1;
    }
    return 0;
}

/* Noise on a held pose: adxl345's low bytes only (see above); mma8452's whole block. */
static int write_noise(int fd, const int pose[3], const int noise[3])
{
    if (is_mma8452)
        return write_pose(fd, pose, noise);
    for (int a = 0; a < 3; ++a)
        if (write_byte(fd, (uint8_t)(ADXL345_DATAX0 + 2 * a), (uint8_t)((pose[a] + noise[a]) & 0xff)) < 0)
            return -1;
    return 0;
}

int main(int argc, char **argv)
{
    const char *bus = NULL, *layout = NULL, *control = NULL;
    long address = -1;
    double rate = 25;
    static const struct option options[] = { { "bus", required_argument, 0, 'b' },
        { "address", required_argument, 0, 'a' }, { "layout", required_argument, 0, 'l' },
        { "rate", required_argument, 0, 'r' }, { "seed", required_argument, 0, 's' },
        { "control", required_argument, 0, 'c' }, { 0, 0, 0, 0 } };
    int opt;
    while ((opt = getopt_long(argc, argv, "", options, NULL)) != -1) {
        switch (opt) {
        case 'b': bus = optarg; break;
        case 'a': address = strtol(optarg, NULL, 0); break;
        case 'l': layout = optarg; break;
        case 'r': rate = atof(optarg); break;
        case 's': rng_state = strtoull(optarg, NULL, 0) | 1; break;
        case 'c': control = optarg; break;
        default: return 64;
        }
    }
    if (!bus || address < 0 || !layout || rate <= 0 || argc - optind != 3 ||
        (strcmp(layout, "adxl345") != 0 && strcmp(layout, "mma8452") != 0)) {
        fprintf(stderr, "usage: iio_player --bus /dev/i2c-N --address A --layout adxl345|mma8452 "
                        "[--rate HZ] [--seed N] [--control FIFO] X Y Z\n");
        return 64;
    }
    is_mma8452 = strcmp(layout, "mma8452") == 0;
    int pose[3] = { atoi(argv[optind]), atoi(argv[optind + 1]), atoi(argv[optind + 2]) };
    const int quiet[3] = { 0, 0, 0 };

    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    const int fd = open(bus, O_RDWR | O_CLOEXEC);
    if (fd < 0)
        die(bus);
    if (ioctl(fd, I2C_SLAVE_FORCE, address) < 0)
        die("I2C_SLAVE_FORCE");
    /* O_RDWR: the pipe neither blocks this open nor reads as ended between the test's writes. */
    const int ctl = control ? open(control, O_RDWR | O_NONBLOCK | O_CLOEXEC) : -1;
    if (control && ctl < 0)
        die(control);
    if (is_mma8452 && write_byte(fd, MMA8452_STATUS, MMA8452_STATUS_READY) < 0)
        die("writing STATUS");
    if (write_pose(fd, pose, quiet) < 0)
        die("writing the first pose");
    printf("iio_player: %s at 0x%02lx on %s, %.1f updates a second\n", layout, address, bus, rate);
    fflush(stdout);

    const long period_ns = (long)(1e9 / rate);
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    char line[256];
    size_t fill = 0;
    unsigned long updates = 0, errors = 0;
    while (!stop) {
        if (ctl >= 0) {
            const ssize_t n = read(ctl, line + fill, sizeof line - 1 - fill);
            if (n > 0)
                fill += (size_t)n;
            char *newline;
            while ((newline = memchr(line, '\n', fill)) != NULL) {
                *newline = '\0';
                int p[3];
                if (sscanf(line, "%d %d %d", &p[0], &p[1], &p[2]) == 3) {
                    memcpy(pose, p, sizeof pose);
                    if (write_pose(fd, pose, quiet) < 0)
                        ++errors;
                    printf("iio_player: pose %d %d %d\n", pose[0], pose[1], pose[2]);
                    fflush(stdout);
                }
                const size_t used = (size_t)(newline - line) + 1;
                memmove(line, line + used, fill - used);
                fill -= used;
            }
            if (fill == sizeof line - 1)
                fill = 0;
        }
        const int noise[3] = { noise_0_to_2(), noise_0_to_2(), noise_0_to_2() };
        if (write_noise(fd, pose, noise) < 0)
            ++errors;
        ++updates;
        next.tv_nsec += period_ns;
        while (next.tv_nsec >= 1000000000L) {
            next.tv_nsec -= 1000000000L;
            ++next.tv_sec;
        }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    }
    printf("iio_player: %lu updates, %lu write errors\n", updates, errors);
    return 0;
}
