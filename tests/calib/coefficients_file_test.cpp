// SPDX-License-Identifier: MIT
// Coefficient file: round trip, atomic save, and each way a file can be corrupt.
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/stat.h>
#include <unistd.h>

#include "calib/coefficients_file.h"

namespace acceld::calib {
namespace {

CoefficientsFile example()
{
    CoefficientsFile f;
    f.sensor.bus = "/dev/i2c-1";
    f.sensor.address = 0x53;
    f.sensor.devid = 0xE5;
    f.sensor.range_g = 2;
    f.sensor.full_resolution = true;
    f.sensor.lsb_per_g = 256;
    f.created = iso8601_utc(1'797'300'243);
    f.method = "auto";
    f.residual_g = 0.0037;
    f.samples = 5123;
    f.poses = 18;
    f.coefficients.K << 0.0039, 0.00001, -0.00002, 0.00001, 0.0040, 0.00003, -0.00002, 0.00003, 0.0038;
    f.coefficients.b = Vec3(11.25, -7.5, 31.0625);
    return f;
}

class CoefficientsFileTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        char tmpl[] = "/tmp/acceld-calib-test-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { std::filesystem::remove_all(dir_); }
    std::string path(const char* name) const { return dir_ + "/" + name; }
    std::string dir_;
};

// The text of example() with one edit applied to its JSON.
std::string edited(const std::function<void(nlohmann::json&)>& edit)
{
    nlohmann::json j = nlohmann::json::parse(to_json_text(example()));
    edit(j);
    return j.dump();
}

void expect_error(const std::string& text, const std::string& fragment)
{
    auto r = parse_coefficients(text, "c.json");
    ASSERT_FALSE(r.ok()) << "accepted: " << text;
    EXPECT_NE(r.error().message().find(fragment), std::string::npos) << r.error().message();
}

TEST(CoefficientsFile, Iso8601)
{
    EXPECT_EQ(iso8601_utc(0), "1970-01-01T00:00:00Z");
    EXPECT_EQ(iso8601_utc(1'797'300'243), "2026-12-15T02:04:03Z");
}

TEST_F(CoefficientsFileTest, SaveAndLoadRoundTripExactly)
{
    const CoefficientsFile f = example();
    ASSERT_TRUE(save_coefficients(path("cal.json"), f).ok());
    auto back = load_coefficients(path("cal.json"));
    ASSERT_TRUE(back.ok()) << back.error().message();
    EXPECT_EQ(back->coefficients.K, f.coefficients.K);
    EXPECT_EQ(back->coefficients.b, f.coefficients.b);
    EXPECT_EQ(back->sensor.bus, f.sensor.bus);
    EXPECT_EQ(back->sensor.address, f.sensor.address);
    EXPECT_EQ(back->sensor.devid, f.sensor.devid);
    EXPECT_EQ(back->sensor.range_g, f.sensor.range_g);
    EXPECT_EQ(back->sensor.full_resolution, f.sensor.full_resolution);
    EXPECT_EQ(back->sensor.lsb_per_g, f.sensor.lsb_per_g);
    EXPECT_EQ(back->created, f.created);
    EXPECT_EQ(back->method, f.method);
    EXPECT_EQ(back->residual_g, f.residual_g);
    EXPECT_EQ(back->samples, f.samples);
    EXPECT_EQ(back->poses, f.poses);
    EXPECT_EQ(back->units, "counts");
}

TEST_F(CoefficientsFileTest, SaveReplacesAtomicallyAndLeavesNoTemporaryFile)
{
    CoefficientsFile f = example();
    ASSERT_TRUE(save_coefficients(path("cal.json"), f).ok());
    f.method = "pso";
    ASSERT_TRUE(save_coefficients(path("cal.json"), f).ok());
    auto back = load_coefficients(path("cal.json"));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(back->method, "pso");
    size_t files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir_)) {
        (void)entry;
        ++files;
    }
    EXPECT_EQ(files, 1u);
    EXPECT_FALSE(save_coefficients(path("no/such/dir/cal.json"), f).ok());
}

TEST_F(CoefficientsFileTest, TemporariesOfInterruptedSavesAreRemovedAndNothingElse)
{
    ASSERT_TRUE(save_coefficients(path("calibration.json"), example()).ok());
    const char* temporaries[]
        = { ".calibration.json.acceld-save-a1B2c3", ".calibration.json.acceld-save-ZZZZZZ" };
    // A user's own copies: before the fix every "calibration.json." + six characters was deleted.
    const char* kept[] = { "calibration.json", "calibration.json.corrupt-20261214T050000Z",
        "calibration.json.12345", "calibration.json.abc-ef", "other.json.a1B2c3", "calibration.jsonXa1B2c3",
        "calibration.json.backup", "calibration.json.before", "calibration.json.2024q1",
        "calibration.json.a1B2c3", ".other.json.acceld-save-a1B2c3", ".calibration.json.acceld-save-a1B2c" };
    for (const char* name : temporaries)
        std::ofstream(path(name)) << "{\"half\":";
    for (const char* name : kept)
        if (!std::filesystem::exists(path(name)))
            std::ofstream(path(name)) << "x";
    std::filesystem::create_directory(path(".calibration.json.acceld-save-dir123")); // not a file: left alone
    EXPECT_EQ(remove_interrupted_saves(path("calibration.json")), 2);
    for (const char* name : temporaries)
        EXPECT_FALSE(std::filesystem::exists(path(name))) << name;
    for (const char* name : kept)
        EXPECT_TRUE(std::filesystem::exists(path(name))) << name;
    EXPECT_TRUE(std::filesystem::is_directory(path(".calibration.json.acceld-save-dir123")));
    EXPECT_TRUE(load_coefficients(path("calibration.json")).ok());
    EXPECT_EQ(remove_interrupted_saves(path("calibration.json")), 0);
    EXPECT_EQ(remove_interrupted_saves(path("missing-dir/calibration.json")), 0);
}

TEST_F(CoefficientsFileTest, APipeBehindASymlinkIsWrittenInPlaceNotRenamedOver)
{
    // What `accelctl calibration export /dev/stdout | ...` meets: a link to a pipe.
    int pipe_fds[2];
    ASSERT_EQ(::pipe(pipe_fds), 0);
    ASSERT_EQ(::fcntl(pipe_fds[0], F_SETPIPE_SZ, 1 << 20) >= 0, true);
    const std::string link = path("stdout");
    ASSERT_EQ(::symlink(("/proc/self/fd/" + std::to_string(pipe_fds[1])).c_str(), link.c_str()), 0);
    ASSERT_TRUE(save_coefficients(link, example()).ok());
    ::close(pipe_fds[1]);
    std::string got;
    char buf[4096];
    for (ssize_t n; (n = ::read(pipe_fds[0], buf, sizeof buf)) > 0;)
        got.append(buf, static_cast<size_t>(n));
    ::close(pipe_fds[0]);
    EXPECT_EQ(got, to_json_text(example()));
    // Before the fix the link was replaced by a regular file.
    struct stat st { };
    ASSERT_EQ(::lstat(link.c_str(), &st), 0);
    EXPECT_TRUE(S_ISLNK(st.st_mode));
}

TEST_F(CoefficientsFileTest, AFifoNobodyReadsIsRefusedAtOnceAndKept)
{
    const std::string fifo = path("fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    auto s = save_coefficients(fifo, example());
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().message().find("nobody reads"), std::string::npos) << s.error().message();
    struct stat st { };
    ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode));
    // The daemon's own file is never written into anything but a regular file.
    auto refused = save_coefficients(fifo, example(), SaveTarget::kRegularFileOnly);
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.error().message().find("a FIFO, not a regular file"), std::string::npos);
    ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

TEST_F(CoefficientsFileTest, ALinkToAFileReplacesTheFileAndKeepsTheLink)
{
    ASSERT_TRUE(save_coefficients(path("real.json"), example()).ok());
    ASSERT_EQ(::symlink("real.json", path("link.json").c_str()), 0);
    auto f = example();
    f.method = "pso";
    ASSERT_TRUE(save_coefficients(path("link.json"), f).ok());
    struct stat st { };
    ASSERT_EQ(::lstat(path("link.json").c_str(), &st), 0);
    EXPECT_TRUE(S_ISLNK(st.st_mode));
    auto back = load_coefficients(path("real.json"));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(back->method, "pso");
    EXPECT_FALSE(save_coefficients(dir_, f).ok()); // a directory
}

TEST_F(CoefficientsFileTest, AFifoIsNotOpenedBlocking)
{
    const std::string fifo = path("calibration.json");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    // Before the fix the open waited for a writer for ever.
    auto loaded = load_coefficients(fifo);
    ASSERT_FALSE(loaded.ok());
    EXPECT_NE(loaded.error().message().find("a FIFO"), std::string::npos) << loaded.error().message();
}

TEST_F(CoefficientsFileTest, MissingAndHugeFilesAreRefused)
{
    auto missing = load_coefficients(path("none.json"));
    ASSERT_FALSE(missing.ok());
    EXPECT_EQ(missing.error().code(), ENOENT);
    {
        std::ofstream out(path("huge.json"));
        out << std::string(kMaxCoefficientsBytes + 1, ' ');
    }
    auto huge = load_coefficients(path("huge.json"));
    ASSERT_FALSE(huge.ok());
    EXPECT_EQ(huge.error().code(), EFBIG);
}

TEST(CoefficientsFileParse, TruncatedFile)
{
    const std::string text = to_json_text(example());
    expect_error(text.substr(0, text.size() / 2), "not valid JSON");
    expect_error("", "not valid JSON");
}

TEST(CoefficientsFileParse, WrongTypes)
{
    expect_error(edited([](auto& j) { j["matrix"][1][2] = "0.1"; }), "matrix[1][2]: expected a number");
    expect_error(
        edited([](auto& j) { j["sensor"]["address"] = 83.5; }), "sensor.address: expected an integer");
    expect_error(edited([](auto& j) { j["sensor"]["full_resolution"] = 1; }), "sensor.full_resolution");
    expect_error(edited([](auto& j) { j["bias"] = { 1, 2 }; }), "bias: expected 3 numbers");
    expect_error(edited([](auto& j) {
        j["matrix"][0] = { 1, 2 };
    }),
        "matrix[0]: expected a row of 3 numbers");
    expect_error("[1, 2, 3]", "expected an object");
}

TEST(CoefficientsFileParse, NonFiniteNumbers)
{
    // JSON has no NaN: a writer that emits it produces null or a bare word.
    expect_error(edited([](auto& j) { j["matrix"][1][2] = nullptr; }), "matrix[1][2]: not a finite number");
    std::string text = edited([](auto& j) { j["bias"][0] = 12345.0; });
    text.replace(text.find("12345.0"), 7, "NaN");
    expect_error(text, "not valid JSON");
    std::string big = edited([](auto& j) { j["bias"][2] = 12345.0; });
    big.replace(big.find("12345.0"), 7, "1e999");
    auto r = parse_coefficients(big, "c.json");
    EXPECT_FALSE(r.ok());
}

TEST(CoefficientsFileParse, SingularOrIllConditionedMatrix)
{
    expect_error(
        edited([](auto& j) { j["matrix"][2] = j["matrix"][1]; }), "matrix: singular or ill-conditioned");
    expect_error(edited([](auto& j) {
        j["matrix"] = { { 1, 0, 0 }, { 0, 1, 0 }, { 0, 0, 1e-6 } };
    }),
        "ill-conditioned");
}

TEST(CoefficientsFileParse, MissingAndUnknownFields)
{
    for (const char* field : { "format", "version", "sensor", "created", "method", "residual_g", "samples",
             "poses", "units", "matrix", "bias" })
        expect_error(edited([&](auto& j) { j.erase(field); }), std::string(field) + ": missing");
    expect_error(edited([](auto& j) { j["sensor"].erase("devid"); }), "sensor.devid: missing");
    expect_error(edited([](auto& j) { j["extra"] = 1; }), "extra: unknown field");
}

TEST(CoefficientsFileParse, WrongFormatVersionUnitsAndValues)
{
    expect_error(edited([](auto& j) { j["version"] = 2; }), "version: 2 is not supported");
    expect_error(edited([](auto& j) { j["format"] = "something-else"; }), "format:");
    expect_error(edited([](auto& j) { j["units"] = "furlongs"; }), "units:");
    expect_error(edited([](auto& j) { j["sensor"]["range_g"] = 3; }), "sensor.range_g");
    expect_error(edited([](auto& j) { j["sensor"]["address"] = 300; }), "sensor.address: 300 out of range");
    expect_error(edited([](auto& j) { j["created"] = "yesterday"; }), "created:");
    expect_error(edited([](auto& j) { j["created"] = "2026-12-14T01:44:03Zjunk"; }), "created:");
    expect_error(edited([](auto& j) { j["created"] = "1-1-1T1:1:1-"; }), "created:");
    expect_error(edited([](auto& j) { j["created"] = "2026-13-40T01:44:03Z"; }), "created:");
    expect_error(edited([](auto& j) { j["residual_g"] = -1; }), "residual_g: negative");
    expect_error(edited([](auto& j) { j["sensor"]["lsb_per_g"] = 0; }), "sensor.lsb_per_g: must be positive");
    // Finite and well conditioned, but no ADXL345 needs it: K = 1e45 made SAMPLE read "g":[,,].
    expect_error(edited([](auto& j) {
        j["matrix"] = { { 1e45, 0, 0 }, { 0, 1e45, 0 }, { 0, 0, 1e45 } };
    }),
        "matrix: scale");
    expect_error(edited([](auto& j) {
        j["matrix"] = { { 1e-45, 0, 0 }, { 0, 1e-45, 0 }, { 0, 0, 1e-45 } };
    }),
        "matrix: scale");
    expect_error(edited([](auto& j) { j["bias"] = { 1e300, 0, 0 }; }), "bias[0]:");
    expect_error(edited([](auto& j) { j["sensor"]["lsb_per_g"] = 1e300; }), "sensor.lsb_per_g:");
    expect_error(edited([](auto& j) { j["format"] = std::string(100000, 'f'); }), "(100000 bytes)");
}

// A device read through a kernel driver: its IIO name and scale travel with the file, address, DEVID
// and range may be unknown, and the i2c-dev file's strictness stays as it was.
TEST(CoefficientsFileParse, ADeviceReadThroughAKernelDriverKeepsItsIioNameAndScale)
{
    CoefficientsFile f = example();
    f.sensor.bus = "i2c-0";
    f.sensor.address = -1;
    f.sensor.devid = -1;
    f.sensor.range_g = 0;
    f.sensor.full_resolution = false;
    f.sensor.iio_name = "adxl345";
    f.sensor.iio_scale = "0.038300";
    const std::string text = to_json_text(f);
    auto back = parse_coefficients(text, "c.json");
    ASSERT_TRUE(back.ok()) << back.error().message();
    EXPECT_EQ(back->sensor.iio_name, "adxl345");
    EXPECT_EQ(back->sensor.iio_scale, "0.038300");
    EXPECT_EQ(back->sensor.bus, "i2c-0");
    EXPECT_EQ(back->sensor.address, -1);
    EXPECT_EQ(back->sensor.devid, -1);
    EXPECT_EQ(back->sensor.range_g, 0);
    // The i2c-dev backend's file names neither, and its address and DEVID stay 7-bit and 8-bit.
    EXPECT_EQ(nlohmann::json::parse(to_json_text(example()))["sensor"].count("iio_name"), 0u);
    expect_error(edited([](auto& j) { j["sensor"]["address"] = -1; }), "sensor.address: -1 out of range");
    expect_error(edited([](auto& j) { j["sensor"]["iio_name"] = "adxl345"; }), "sensor.iio_scale: missing");
    expect_error(edited([](auto& j) {
        j["sensor"]["iio_name"] = "";
        j["sensor"]["iio_scale"] = "0.0383";
    }),
        "sensor.iio_name: must be 1 to 64 characters");
    expect_error(edited([](auto& j) {
        j["sensor"]["iio_name"] = 5;
        j["sensor"]["iio_scale"] = "0.0383";
    }),
        "sensor.iio_name: expected a string");
}

// The fit's residual sets the health monitor's allowance: 1e300 was accepted and made it infinite (every
// verdict ok, "expected within nan mg"). A residual is what a fit of |g| leaves, under 1 g; the method is
// one the engine has.
TEST(CoefficientsFileParse, ResidualAndMethodMustBeWhatAFitWrites)
{
    expect_error(
        edited([](auto& j) { j["residual_g"] = 1e300; }), "residual_g: 1e+300 g is not what a fit leaves");
    expect_error(
        edited([](auto& j) { j["residual_g"] = 1.5; }), "residual_g: 1.5 g is not what a fit leaves");
    expect_error(edited([](auto& j) { j["method"] = "bogus"; }), "method: \"bogus\" is not a method");
    expect_error(edited([](auto& j) { j["method"] = std::string(100000, 'm'); }), "(100000 bytes)");
    for (const char* m : { "auto", "pso", "pso12", "six-position" })
        EXPECT_TRUE(parse_coefficients(edited([m](auto& j) { j["method"] = m; }), "c.json").ok()) << m;
    EXPECT_TRUE(parse_coefficients(edited([](auto& j) { j["residual_g"] = 0.9; }), "c.json").ok());
}

TEST(CoefficientsFileParse, AcceptsTheFileItWrites)
{
    auto r = parse_coefficients(to_json_text(example()), "c.json");
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_EQ(r->coefficients.b, example().coefficients.b);
}

} // namespace
} // namespace acceld::calib
