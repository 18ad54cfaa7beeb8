// SPDX-License-Identifier: MIT
// A spirit level in the terminal: a bubble that moves with pitch and roll, from acceld's stream, in the
// program's own poll() loop beside standard input (q and Enter quit). Shows acceld_fd(),
// acceld_next() with no wait, and a reconnection when the daemon restarts.
//   cc level.c $(pkg-config --cflags --libs acceld) -lm -o level && ./level
#include <acceld/acceld.h>
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

enum { kWidth = 41 }; // columns of the scale: odd, so that 0 has its own
static const double kFullScaleDeg = 5.0; // the scale's ends

// One line: the roll scale with the bubble, and the angles (device frame).
static void draw(const struct acceld_sample* s)
{
    const double pitch = s->pitch, roll = s->roll;
    char scale[kWidth + 1];
    memset(scale, '-', kWidth);
    scale[kWidth / 2] = '|';
    double x = roll / kFullScaleDeg;
    x = x < -1 ? -1 : x > 1 ? 1 : x;
    scale[(int)lround((x + 1) / 2 * (kWidth - 1))] = 'O';
    scale[kWidth] = '\0';
    const int level = fabs(pitch) < 0.1 && fabs(roll) < 0.1;
    printf("\r[%s] pitch %+6.2f  roll %+6.2f %s%s ", scale, pitch, roll, level ? "LEVEL" : "     ",
        s->calibrated ? "" : " (uncalibrated)");
    fflush(stdout);
}

int main(void)
{
    int r;
    struct acceld_client* c = acceld_open(NULL, &r);
    if (!c) {
        fprintf(stderr, "level: cannot connect to acceld: %s\n", acceld_strerror(r));
        return 69;
    }
    if ((r = acceld_watch(c, 20, 0)) != 0) {
        fprintf(stderr, "level: %s\n", acceld_strerror(r));
        acceld_close(c);
        return 69;
    }
    printf("q, Enter: quit.\n");
    struct acceld_sample s = { 0 };
    for (;;) {
        struct pollfd fds[2]
            = { { .fd = STDIN_FILENO, .events = POLLIN }, { .fd = acceld_fd(c), .events = POLLIN } };
        if (poll(fds, 2, 2000) < 0 && errno != EINTR)
            break;
        if (fds[0].revents & (POLLIN | POLLHUP)) {
            char line[64];
            if (!fgets(line, sizeof line, stdin) || line[0] == 'q')
                break;
        }
        // Every sample the socket holds now; the newest is drawn.
        while ((r = acceld_next(c, &s, 0)) == 0)
            draw(&s);
        if (r == -ECONNRESET) {
            printf("\nlevel: acceld went away; waiting for it\n");
            if ((r = acceld_reconnect(c, 30000)) != 0) {
                fprintf(stderr, "level: %s\n", acceld_strerror(r));
                break;
            }
        } else if (r != -EAGAIN && r != -EPROTO) {
            fprintf(stderr, "\nlevel: %s\n", acceld_strerror(r));
            break;
        }
    }
    printf("\n");
    acceld_close(c);
    return 0;
}
