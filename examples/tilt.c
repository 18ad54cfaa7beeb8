// SPDX-License-Identifier: MIT
// Prints pitch and roll from acceld ten times a second: the smallest whole program with libacceld.
//   cc tilt.c $(pkg-config --cflags --libs acceld) -o tilt && ./tilt 20
#include <acceld/acceld.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char** argv)
{
    long count = argc > 1 ? strtol(argv[1], NULL, 10) : 10; // samples to print; 0: until interrupted
    int error;
    struct acceld_client* c = acceld_open(NULL, &error); // $ACCELD_SOCKET, else /run/acceld/acceld.sock
    if (!c) {
        fprintf(stderr, "tilt: cannot connect to acceld: %s\n", acceld_strerror(error));
        return 69;
    }
    if ((error = acceld_watch(c, 10, 0)) != 0) {
        fprintf(stderr, "tilt: %s\n", acceld_strerror(error));
        acceld_close(c);
        return 69;
    }
    struct acceld_sample s;
    for (long i = 0; count == 0 || i < count; ++i) {
        if ((error = acceld_next(c, &s, 5000)) != 0) {
            fprintf(stderr, "tilt: %s\n", acceld_strerror(error));
            break;
        }
        printf(
            "pitch %+7.2f  roll %+7.2f  %s\n", s.pitch, s.roll, s.calibrated ? "calibrated" : "uncalibrated");
        fflush(stdout);
    }
    acceld_close(c);
    return error == 0 ? 0 : 69;
}
