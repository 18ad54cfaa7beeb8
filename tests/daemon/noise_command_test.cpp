// SPDX-License-Identifier: MIT
// accelctl noise end to end: offline on recording files (and the refusals), and recorded through the
// real acceld on the simulated sensor.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "test_daemon.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;

// A still recording in counts (256 per g), flat, with `lsb` counts of white noise, as a CSV file.
std::string write_still_csv(const std::string& path, double seconds, double lsb, bool turn_half_way = false)
{
    std::ofstream out(path);
    out << "t,x,y,z\n";
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n01(0.0, 1.0);
    const auto n = static_cast<size_t>(seconds * 100);
    for (size_t i = 0; i < n; ++i) {
        double y = 0, z = 256;
        if (turn_half_way && i > n / 2) {
            const double a = std::min(1.0, static_cast<double>(i - n / 2) / 100.0) * 0.5;
            y = 256 * std::sin(a);
            z = 256 * std::cos(a);
        }
        out << static_cast<double>(i) / 100.0 << "," << lsb * n01(rng) << "," << y + lsb * n01(rng) << ","
            << z + lsb * n01(rng) << "\n";
    }
    return path;
}

TEST(NoiseCommand, OfflineFiguresJsonKalibrAndReport)
{
    const auto dir = std::filesystem::temp_directory_path() / ("acceld-noise-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string csv = write_still_csv((dir / "still.csv").string(), 120, 0.75);
    std::string out;
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", csv, "--json", "--kalibr",
                              (dir / "imu.yaml").string(), "--report", (dir / "allan.svg").string() },
                  &out),
        0)
        << out;
    const json j = json::parse(out);
    // 0.75 counts at 100 Hz and 256 per g: 0.293 mg/sqrt(Hz).
    EXPECT_NEAR(j["axes"]["z"]["noise_density"].get<double>() / (0.75 / 256 / 10), 1.0, 0.1);
    EXPECT_EQ(j["units"], "counts");
    std::ifstream yaml(dir / "imu.yaml");
    std::string y;
    for (std::string line; std::getline(yaml, line);)
        y += line + "\n";
    EXPECT_NE(y.find("accelerometer_noise_density: 2."), std::string::npos) << y; // 2.9e-3 m/s^2/sqrt(Hz)
    EXPECT_TRUE(std::filesystem::file_size(dir / "allan.svg") > 1000);

    // The table names the datasheet's figures.
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", csv }, &out), 0);
    EXPECT_NE(out.find("datasheet (ADXL345"), std::string::npos) << out;

    // Refusals: a recording that moved (65), a missing file (66), neither or both sources (64).
    const std::string moved = write_still_csv((dir / "moved.csv").string(), 60, 0.75, true);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", moved }, &out), 65);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", (dir / "none.csv").string() }, &out), 66);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "noise" }, &out), 64);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", csv, "--duration", "10" }, &out), 64);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", csv, "--output-rate" }, &out), 64);
    std::filesystem::remove_all(dir);
}

// A constant recording (quantised flat: noise below one count, or a stuck sensor) has no noise to
// measure. Before, it was analysed as any other: density "-" and a Kalibr file of zero noise, which tells
// Kalibr the accelerometer is perfect. Now it is refused in words (65), and no Kalibr file is written.
TEST(NoiseCommand, AConstantRecordingHasNoNoiseToMeasureAndGetsNoKalibrFile)
{
    const std::string dir = ::testing::TempDir() + "noise-constant";
    std::filesystem::create_directories(dir);
    const std::string csv = dir + "/flat.csv";
    {
        std::ofstream out(csv);
        out << "t,x,y,z\n";
        for (int i = 0; i < 3000; ++i)
            out << i / 100.0 << ",0,0,256\n";
    }
    std::string out, err;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", csv, "--kalibr", dir + "/imu.yaml" }, &out,
                  20000, &err),
        65)
        << out << err;
    EXPECT_NE(err.find("no noise to measure"), std::string::npos) << err;
    EXPECT_NE(err.find("quantised flat"), std::string::npos) << err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/imu.yaml"));
    std::filesystem::remove_all(dir);
}

// A path that leads to no file is "no input" (66), however it fails: missing, a loop of symbolic links,
// a file taken for a directory. Before, a loop of links exited 65 as if the data were bad.
TEST(NoiseCommand, AnInputPathThatLeadsToNoFileIsNoInput)
{
    const std::string dir = ::testing::TempDir() + "noise-loop";
    std::filesystem::create_directories(dir);
    std::filesystem::remove(dir + "/a");
    std::filesystem::remove(dir + "/b");
    std::filesystem::create_symlink(dir + "/b", dir + "/a");
    std::filesystem::create_symlink(dir + "/a", dir + "/b");
    const std::string file = write_still_csv(dir + "/still.csv", 20, 0.75);
    for (const std::string& path : { dir + "/a", file + "/x", dir + "/missing.csv" }) {
        for (const char* command : { "noise", "fit" }) {
            std::string out, err;
            EXPECT_EQ(run_program({ ACCELCTL_BINARY, command, "--input", path }, &out, 20000, &err), 66)
                << command << " " << path << ": " << err;
        }
    }
    std::filesystem::remove_all(dir);
}

TEST(NoiseCommand, RecordsEveryDeviceSampleThroughTheDaemon)
{
    // 40 Hz output from 200 Hz device samples (the default): --duration records the 200 Hz ones.
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    const std::string saved = d.dir() + "/noise.csv";
    std::string out;
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "noise", "--duration", "12", "--json",
                              "--save", saved },
                  &out, 60000),
        0)
        << out << d.log();
    const json j = json::parse(out);
    EXPECT_NEAR(j["rate_hz"].get<double>(), 200, 2);
    EXPECT_GE(j["samples"].get<double>(), 11.5 * 200);
    EXPECT_GT(j["duration_s"].get<double>(), 11.0);
    // The datasheet's line is the native rate's.
    EXPECT_DOUBLE_EQ(j["datasheet"]["rate_hz"].get<double>(), 200);
    // The simulated part has the datasheet's noise (x, y 0.75 and z 1.1 LSB rms at 100 Hz, about 256
    // LSB/g): a density of 293 and 430 ug/sqrt(Hz), plus the rounding to counts.
    const double z = j["axes"]["z"]["noise_density"].get<double>();
    EXPECT_NEAR(z / (1.1 / 256 / 10), 1.0, 0.2) << out;
    EXPECT_NEAR(j["axes"]["x"]["noise_density"].get<double>() / (0.75 / 256 / 10), 1.0, 0.2) << out;
    // Unaveraged: the per-sample rms is the device's at 200 Hz (1.1 sqrt(2) LSB on z, 6.1 mg), not
    // that of five-sample means (2.7 mg).
    EXPECT_NEAR(j["axes"]["z"]["sample_rms"].get<double>() / (1.1 * std::sqrt(2.0) / 256), 1.0, 0.2) << out;
    EXPECT_EQ(j["warnings"].size(), 0u) << out;
    // The saved recording holds the device samples in whole counts and gives the same figures offline.
    std::ifstream csv(saved);
    std::string header, first;
    std::getline(csv, header);
    std::getline(csv, first);
    EXPECT_EQ(header, "t,x,y,z");
    EXPECT_EQ(first.find('.', first.find(',')), std::string::npos) << first;
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "noise", "--input", saved, "--json" }, &out), 0);
    EXPECT_NEAR(json::parse(out)["axes"]["z"]["noise_density"].get<double>(), z, 1e-3 * z);
    EXPECT_EQ(d.stop(), 0);
}

TEST(NoiseCommand, OutputRateRecordsTheAveragedSamplesTheDaemonServes)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::string out;
    ASSERT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "noise", "--duration", "10", "--json",
                              "--output-rate" },
                  &out, 60000),
        0)
        << out << d.log();
    const json j = json::parse(out);
    EXPECT_NEAR(j["rate_hz"].get<double>(), 40, 1);
    // Block means of white noise keep the density but not the per-sample rms, and it says so.
    const double z = j["axes"]["z"]["noise_density"].get<double>();
    EXPECT_NEAR(z / (1.1 / 256 / 10), 1.0, 0.3) << out;
    EXPECT_LT(j["axes"]["z"]["sample_rms"].get<double>(), 0.6 * 1.1 * std::sqrt(2.0) / 256) << out;
    EXPECT_DOUBLE_EQ(j["datasheet"]["rate_hz"].get<double>(), 200);
    ASSERT_GE(j["warnings"].size(), 1u) << out;
    EXPECT_NE(j["warnings"][0].get<std::string>().find("averages"), std::string::npos) << out;
    EXPECT_EQ(d.stop(), 0);
}

TEST(NoiseCommand, AnOutputPathItCannotWriteIsRefusedBeforeRecording)
{
    const std::string dir = ::testing::TempDir() + "noise-outputs";
    std::filesystem::create_directories(dir);
    // No daemon at the socket: a refusal that comes first was found before any recording began.
    const std::string socket = dir + "/no-daemon.sock";
    std::string out, err;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", socket, "noise", "--duration", "60", "--save", dir },
                  &out, 120000, &err),
        73);
    EXPECT_NE(err.find(dir + ": a directory, not a regular file"), std::string::npos) << err;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", socket, "noise", "--duration", "60", "--report",
                              dir + "/missing/allan.svg" },
                  &out, 120000, &err),
        73);
    EXPECT_NE(err.find("its directory " + dir + "/missing"), std::string::npos) << err;
    // A writable path goes on to the recording, which finds no daemon.
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", socket, "noise", "--duration", "60", "--kalibr",
                              dir + "/imu.yaml" },
                  &out, 120000, &err),
        69);
    EXPECT_FALSE(std::filesystem::exists(dir + "/imu.yaml"));
    std::filesystem::remove_all(dir);
}

TEST(NoiseCommand, RefusesARecordLongerThanItKeeps)
{
    // 86400 s at 3200 Hz would be 276 million device samples.
    TestDaemon d({ "--simulate" }, "[sensor]\nrate_hz = 3200\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::string out;
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "noise", "--duration", "86400" }, &out), 64);
    EXPECT_EQ(d.stop(), 0);
}

} // namespace
} // namespace acceld::test
