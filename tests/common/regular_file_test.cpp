// SPDX-License-Identifier: MIT
// RegularFile: a FIFO, a directory or a device never blocks and is refused; sizes are bounded.
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/regular_file.h"

namespace acceld {
namespace {

class RegularFileTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        char tmpl[] = "/tmp/regular_file_test.XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { std::system(("rm -rf " + dir_).c_str()); }
    std::string write(const std::string& name, const std::string& text)
    {
        const std::string path = dir_ + "/" + name;
        std::ofstream(path, std::ios::binary) << text;
        return path;
    }
    std::string dir_;
};

TEST_F(RegularFileTest, ReadsARegularFile)
{
    const std::string path = write("a.txt", "hello\n");
    auto text = read_regular_file(path, 1024);
    ASSERT_TRUE(text) << text.error().message();
    EXPECT_EQ(*text, "hello\n");
}

TEST_F(RegularFileTest, MissingFileKeepsItsErrno)
{
    auto text = read_regular_file(dir_ + "/absent", 1024);
    ASSERT_FALSE(text);
    EXPECT_EQ(text.error().code(), ENOENT);
}

TEST_F(RegularFileTest, FifoIsRefusedWithoutBlocking)
{
    const std::string fifo = dir_ + "/fifo";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    // Before the fix, open(2) waited for a writer that never comes; the test would hang to its timeout.
    const auto start = std::chrono::steady_clock::now();
    auto text = read_regular_file(fifo, 1024);
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
    ASSERT_FALSE(text);
    EXPECT_EQ(text.error().code(), EINVAL);
    EXPECT_NE(text.error().message().find("a FIFO"), std::string::npos) << text.error().message();
}

TEST_F(RegularFileTest, DirectoryIsRefused)
{
    auto text = read_regular_file(dir_, 1024);
    ASSERT_FALSE(text);
    EXPECT_EQ(text.error().code(), EISDIR);
}

TEST_F(RegularFileTest, DeviceIsRefused)
{
    auto text = read_regular_file("/dev/zero", 1024);
    ASSERT_FALSE(text);
    EXPECT_EQ(text.error().code(), EINVAL);
    EXPECT_NE(text.error().message().find("character device"), std::string::npos);
}

TEST_F(RegularFileTest, TooLargeIsRefused)
{
    const std::string path = write("big", std::string(2048, 'x'));
    auto text = read_regular_file(path, 1024);
    ASSERT_FALSE(text);
    EXPECT_EQ(text.error().code(), EFBIG);
    auto exact = read_regular_file(path, 2048);
    ASSERT_TRUE(exact);
    EXPECT_EQ(exact->size(), 2048u);
}

TEST_F(RegularFileTest, ProcFileWithSizeZeroIsReadToItsEnd)
{
    auto text = read_regular_file("/proc/self/status", 1 << 20);
    ASSERT_TRUE(text) << text.error().message();
    EXPECT_NE(text->find("Pid:"), std::string::npos);
    auto bounded = read_regular_file("/proc/self/status", 16);
    ASSERT_FALSE(bounded);
    EXPECT_EQ(bounded.error().code(), EFBIG);
}

TEST_F(RegularFileTest, CheckSaveTargetSaysWhatSaveFileWouldRefuseAndWritesNothing)
{
    EXPECT_TRUE(check_save_target(dir_ + "/new.csv"));
    EXPECT_TRUE(check_save_target(write("old.csv", "kept")));
    EXPECT_TRUE(check_save_target("/dev/null")); // written in place
    auto is_dir = check_save_target(dir_);
    ASSERT_FALSE(is_dir);
    EXPECT_NE(is_dir.error().message().find("a directory"), std::string::npos) << is_dir.error().message();
    auto no_dir = check_save_target(dir_ + "/missing/new.csv");
    ASSERT_FALSE(no_dir);
    EXPECT_EQ(no_dir.error().code(), ENOENT);
    auto file_as_dir = check_save_target(dir_ + "/old.csv/new.csv");
    ASSERT_FALSE(file_as_dir);
    EXPECT_EQ(file_as_dir.error().code(), ENOTDIR);
    EXPECT_FALSE(check_save_target("/dev/null", SaveTarget::kRegularFileOnly));
    // Nothing was created or changed.
    EXPECT_NE(::access((dir_ + "/new.csv").c_str(), F_OK), 0);
    EXPECT_EQ(*read_regular_file(dir_ + "/old.csv", 64), "kept");
}

TEST(QuotedExcerpt, CutsLongTextAndSaysItsSize)
{
    EXPECT_EQ(quoted_excerpt("short"), "\"short\"");
    const std::string line(20 << 20, 'a');
    const std::string cut = quoted_excerpt(line, 10);
    EXPECT_EQ(cut, "\"aaaaaaaaaa...\" (20971520 bytes)");
}

} // namespace
} // namespace acceld
