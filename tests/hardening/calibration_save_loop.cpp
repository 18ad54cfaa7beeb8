// SPDX-License-Identifier: MIT
// A process that saves a calibration over and over with calib's save function, alternating two
// versions, until it is killed: the victim of the crash-during-save test. Prints "ready" once the
// first save completed so that the test kills it only while it is saving.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "calib/coefficients_file.h"

// Version `v` differs in the method name and the bias, so a reader can tell which it got.
acceld::calib::CoefficientsFile version(int v)
{
    acceld::calib::CoefficientsFile f;
    f.created = "2026-12-14T00:00:00Z";
    f.method = v == 0 ? "six-position" : "pso";
    f.residual_g = 0.004 + 0.001 * v;
    f.samples = 1000 + static_cast<size_t>(v);
    f.poses = 12;
    f.coefficients.K = acceld::calib::Mat3::Identity() / 256.0;
    f.coefficients.b = acceld::calib::Vec3(1.0 + v, -2.0, 3.0);
    return f;
}

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: calibration_save_loop PATH\n");
        return 64;
    }
    const std::string path = argv[1];
    const acceld::calib::CoefficientsFile files[2] = { version(0), version(1) };
    for (unsigned long i = 1;; ++i) {
        if (auto s = acceld::calib::save_coefficients(path, files[i % 2]); !s) {
            std::fprintf(stderr, "save %lu: %s\n", i, s.error().message().c_str());
            return 1;
        }
        if (i == 1) {
            std::printf("ready\n");
            std::fflush(stdout);
        }
    }
}
