// SPDX-License-Identifier: MIT
// CalibrationStore: what is corrupt (read and unparsable) and what is not (not read), what it removes,
// the names it sets files aside under, and a reset that changes nothing unless the file went.
#include <filesystem>
#include <fstream>
#include <set>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/regular_file.h"
#include "daemon/calibration_store.h"

namespace acceld::daemon {
namespace {

namespace fs = std::filesystem;

calib::SensorIdentity simulated()
{
    calib::SensorIdentity s;
    s.bus = "simulated";
    s.address = 0x53;
    s.devid = 0xE5;
    return s;
}

calib::CoefficientsFile good_file(const std::string& method = "auto")
{
    calib::CoefficientsFile f;
    f.sensor = simulated();
    f.created = "2026-12-14T00:00:00Z";
    f.method = method;
    f.residual_g = 0.004;
    f.samples = 1000;
    f.poses = 12;
    f.coefficients.K = calib::Mat3::Identity() / 256.0;
    return f;
}

class CalibrationStoreTest : public testing::Test {
protected:
    void SetUp() override
    {
        char tmpl[] = "/tmp/acceld-store-test-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override
    {
        ::chmod(dir_.c_str(), 0755);
        fs::remove_all(dir_);
    }
    std::string path(const std::string& name) const { return dir_ + "/" + name; }
    void write(const std::string& name, const std::string& text) const
    {
        std::ofstream(path(name), std::ios::binary) << text;
    }
    std::set<std::string> names() const
    {
        std::set<std::string> out;
        for (const auto& e : fs::directory_iterator(dir_))
            out.insert(e.path().filename().string());
        return out;
    }
    std::string dir_;
};

TEST_F(CalibrationStoreTest, AnOpenErrorKeepsTheFileAndTheCalibrationInForce)
{
    CalibrationStore store(dir_);
    ASSERT_TRUE(store.save_and_apply(good_file()).ok());
    ASSERT_NE(store.load(simulated()).find("loaded"), std::string::npos);
    ASSERT_NE(store.active(), nullptr);

    // Out of descriptors, as at SIGHUP with every client slot taken.
    rlimit old {};
    ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &old), 0);
    rlimit low = old;
    low.rlim_cur = 64;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
    std::vector<int> held;
    for (int fd; (fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC)) >= 0;)
        held.push_back(fd);
    const int open_errno = errno;
    const std::string report = store.load(simulated());
    for (int fd : held)
        ::close(fd);
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &old), 0);
    ASSERT_EQ(open_errno, EMFILE);

    // Before the fix: "corrupt calibration file: opening ...: Too many open files", the file renamed.
    EXPECT_EQ(report.find("corrupt"), std::string::npos) << report;
    EXPECT_NE(report.find("Too many open files"), std::string::npos) << report;
    EXPECT_NE(report.find("left in place"), std::string::npos) << report;
    EXPECT_NE(report.find("is kept"), std::string::npos) << report;
    ASSERT_NE(store.active(), nullptr) << report;
    EXPECT_EQ(names(), std::set<std::string> { "calibration.json" });
    EXPECT_NE(store.load(simulated()).find("loaded"), std::string::npos);
}

TEST_F(CalibrationStoreTest, AFifoInPlaceOfTheFileIsNeitherOpenedBlockingNorSetAside)
{
    ASSERT_EQ(::mkfifo(path("calibration.json").c_str(), 0644), 0);
    CalibrationStore store(dir_);
    // Before the fix the open waited for a writer: the daemon hung before its first VERSION.
    const std::string report = store.load(simulated());
    EXPECT_NE(report.find("a FIFO"), std::string::npos) << report;
    EXPECT_EQ(report.find("corrupt"), std::string::npos) << report;
    EXPECT_EQ(store.active(), nullptr);
    EXPECT_EQ(names(), std::set<std::string> { "calibration.json" });
    // Nor is a save written into it or renamed over it.
    EXPECT_FALSE(store.save_and_apply(good_file()).ok());
    struct stat st { };
    ASSERT_EQ(::lstat(path("calibration.json").c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

TEST_F(CalibrationStoreTest, OnlyItsOwnTemporariesAreRemoved)
{
    CalibrationStore store(dir_);
    ASSERT_TRUE(store.save_and_apply(good_file()).ok());
    const std::set<std::string> users = { "calibration.json.backup", "calibration.json.before",
        "calibration.json.2024q1", "calibration.json.a1B2c3" };
    for (const auto& name : users)
        write(name, "{\"kept\": true}");
    write(".calibration.json.acceld-save-Q7xk2P", "{\"method\":"); // what a killed save leaves
    store.load(simulated());
    std::set<std::string> expected = users;
    expected.insert("calibration.json");
    // Before the fix the four users' files, all six characters after the dot, were deleted.
    EXPECT_EQ(names(), expected);
}

TEST_F(CalibrationStoreTest, TwoCorruptFilesInTheSameSecondKeepBoth)
{
    CalibrationStore store(dir_);
    write("calibration.json", "{\"first\":");
    EXPECT_NE(store.load(simulated()).find("corrupt"), std::string::npos);
    write("calibration.json", "{\"second\":");
    EXPECT_NE(store.load(simulated()).find("corrupt"), std::string::npos);
    write("calibration.json", "{\"third\":");
    EXPECT_NE(store.load(simulated()).find("corrupt"), std::string::npos);
    std::set<std::string> contents;
    for (const auto& name : names()) {
        EXPECT_EQ(name.rfind("calibration.json.corrupt-", 0), 0u) << name;
        auto text = read_regular_file(path(name), 1 << 20);
        ASSERT_TRUE(text) << text.error().message();
        contents.insert(*text);
    }
    // Before the fix the second rename replaced the first within a second.
    EXPECT_EQ(contents, (std::set<std::string> { "{\"first\":", "{\"second\":", "{\"third\":" }));
}

TEST_F(CalibrationStoreTest, AFailedResetChangesNothing)
{
    CalibrationStore store(dir_);
    ASSERT_TRUE(store.save_and_apply(good_file()).ok());
    // A state directory the daemon cannot write: root bypasses the mode, so the reset runs as nobody
    // in a child when the test runs as root.
    ASSERT_EQ(::chmod(dir_.c_str(), 0555), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        if (::geteuid() == 0 && ::setuid(65534) != 0)
            ::_exit(10);
        const bool failed = !store.reset().ok();
        const bool kept = store.active() != nullptr && store.to_json()["calibrated"] == true;
        ::_exit(failed ? (kept ? 0 : 2) : 1);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    // 1: the reset succeeded though it could not remove the file; 2 (before the fix): it failed and
    // dropped the calibration in memory anyway.
    EXPECT_EQ(WEXITSTATUS(status), 0);
    EXPECT_TRUE(fs::exists(path("calibration.json")));
    ASSERT_EQ(::chmod(dir_.c_str(), 0755), 0);
    ASSERT_TRUE(store.reset().ok());
    EXPECT_EQ(store.active(), nullptr);
    EXPECT_FALSE(fs::exists(path("calibration.json")));
}

} // namespace
} // namespace acceld::daemon
