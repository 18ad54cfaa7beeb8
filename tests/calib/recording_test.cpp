// SPDX-License-Identifier: MIT
// Recording loader: layouts, header names, units hints and the errors for bad input.
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "calib/recording.h"

namespace acceld::calib {
namespace {

TEST(Recording, ParsesCsvWithTxyzHeaderAndIgnoresOtherColumns)
{
    auto r = parse_recording("T,temp,X,Y,Z\n0.00,25,1,2,3\n0.01,25,4,5,6\n", "a.csv");
    ASSERT_TRUE(r.ok()) << r.error().message();
    ASSERT_EQ(r->size(), 2u);
    EXPECT_TRUE(r->has_time());
    EXPECT_DOUBLE_EQ(r->t[1], 0.01);
    EXPECT_EQ(r->h[1], Eigen::Vector3d(4, 5, 6));
}

TEST(Recording, ParsesAxStyleNamesWithoutTimeAndReadsTheUnit)
{
    auto r = parse_recording("ax (g),ay (g),az (g)\r\n-0.02,0.1,0.99\r\n0,0,1\r\n", "b.csv");
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_FALSE(r->has_time());
    EXPECT_EQ(r->units, Units::kG);
    EXPECT_DOUBLE_EQ(r->h[0].x(), -0.02);
    auto s = parse_recording("time;acc_x;acc_y;acc_z\n1;+1e2;2.5E-1;-3\n", "c.csv");
    ASSERT_TRUE(s.ok()) << s.error().message();
    EXPECT_EQ(s->h[0], Eigen::Vector3d(100, 0.25, -3));
}

TEST(Recording, ParsesImuTkWhitespaceColumnsAndSkipsComments)
{
    auto r = parse_recording(
        "# imu_tk\n   2.98e-02   3.3108e+04   3.3329e+04   3.6429e+04\n\n 3.98e-02 1 2 3\n", "d.mat");
    ASSERT_TRUE(r.ok()) << r.error().message();
    ASSERT_EQ(r->size(), 2u);
    EXPECT_DOUBLE_EQ(r->t[0], 0.0298);
    EXPECT_DOUBLE_EQ(r->h[0].z(), 36429);
}

TEST(Recording, ErrorsNameTheLineAndTheColumn)
{
    auto bad = parse_recording("x,y,z\n1,2,3\n1,oops,3\n", "e.csv");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message().find("e.csv:3"), std::string::npos) << bad.error().message();
    EXPECT_NE(bad.error().message().find("column y"), std::string::npos);

    auto nan = parse_recording("x,y,z\n1,2,3\n1,2,nan\n", "f.csv");
    ASSERT_FALSE(nan.ok());
    EXPECT_NE(nan.error().message().find("f.csv:3: column z: not a finite number"), std::string::npos)
        << nan.error().message();

    auto inf = parse_recording("0 1 2 inf\n", "g.txt");
    ASSERT_FALSE(inf.ok());
    EXPECT_NE(inf.error().message().find("not a finite number"), std::string::npos);

    auto short_line = parse_recording("t,x,y,z\n0,1,2,3\n0.1,1,2\n", "h.csv");
    ASSERT_FALSE(short_line.ok());
    EXPECT_NE(short_line.error().message().find("h.csv:3"), std::string::npos);
}

TEST(Recording, RefusesHeadersWithoutAxesAndTimeGoingBackwards)
{
    EXPECT_FALSE(parse_recording("a,b,c\n1,2,3\n", "i.csv").ok());
    EXPECT_FALSE(parse_recording("x,y,x\n1,2,3\n", "j.csv").ok());
    EXPECT_FALSE(parse_recording("1 2\n", "k.txt").ok());
    auto back = parse_recording("1 0 0 1\n0.5 0 0 1\n", "l.txt");
    ASSERT_FALSE(back.ok());
    EXPECT_NE(back.error().message().find("backwards"), std::string::npos);
    EXPECT_FALSE(parse_recording("# only a comment\n", "m.txt").ok());
}

TEST(Recording, SemicolonSeparatedFilesWithDecimalCommasAreRead)
{
    // A spreadsheet's export in much of Europe: ';' between fields, ',' in numbers, no header. Before
    // the fix: "header must name the x, y and z columns".
    auto r = parse_recording("0,00;0,02;-0,01;0,99\n0,01;0,03;-0,02;1,01\n", "eu.csv");
    ASSERT_TRUE(r.ok()) << r.error().message();
    ASSERT_EQ(r->size(), 2u);
    EXPECT_TRUE(r->has_time());
    EXPECT_DOUBLE_EQ(r->t[1], 0.01);
    EXPECT_DOUBLE_EQ(r->h[1].z(), 1.01);
    auto xyz = parse_recording("12;-3;250\n13;-4;251\n", "plain.csv");
    ASSERT_TRUE(xyz.ok()) << xyz.error().message();
    EXPECT_EQ(xyz->h[0], Eigen::Vector3d(12, -3, 250));
}

TEST(Recording, AFirstLineThatIsNeitherNumbersNorAHeaderSaysWhatItSaw)
{
    auto r = parse_recording("12|-3|250\n", "pipes.csv");
    ASSERT_FALSE(r.ok());
    const std::string m = r.error().message();
    EXPECT_NE(m.find("neither 3 or 4 numbers nor a header"), std::string::npos) << m;
    EXPECT_NE(m.find("\"12|-3|250\""), std::string::npos) << m;
    EXPECT_NE(m.find("1 field separated by blanks"), std::string::npos) << m;
    auto semi = parse_recording("a;b;c\n1;2;3\n", "semi.csv");
    ASSERT_FALSE(semi.ok());
    EXPECT_NE(semi.error().message().find("3 fields separated by semicolons"), std::string::npos)
        << semi.error().message();
}

TEST(Recording, ErrorsCutALongLine)
{
    const std::string huge(20u << 20, '7');
    for (const std::string& text : { "x,y,z\n1,2," + huge + "q\n", huge + "q,y,z\n1,2,3\n" }) {
        auto r = parse_recording(text, "long.csv");
        ASSERT_FALSE(r.ok());
        // Before the fix the whole 20 MB line was in the message.
        EXPECT_LT(r.error().message().size(), 400u) << r.error().message().substr(0, 400);
        EXPECT_NE(r.error().message().find("bytes)"), std::string::npos)
            << r.error().message().substr(0, 400);
    }
}

TEST(Recording, AFifoOrADeviceIsRefusedWithoutBlocking)
{
    char tmpl[] = "/tmp/acceld-recording-test-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const std::string fifo = std::string(tmpl) + "/fifo.csv";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    // Before the fix `fit --input FIFO` and `--replay FIFO` waited in open(2) for a writer.
    auto r = load_recording(fifo);
    ::unlink(fifo.c_str());
    ::rmdir(tmpl);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message().find("a FIFO"), std::string::npos) << r.error().message();
    auto zero = load_recording("/dev/zero");
    ASSERT_FALSE(zero.ok());
    EXPECT_NE(zero.error().message().find("character device"), std::string::npos) << zero.error().message();
    auto dir = load_recording("/tmp");
    ASSERT_FALSE(dir.ok());
    EXPECT_EQ(dir.error().code(), EISDIR);
}

TEST(Recording, MissingFileIsENOENT)
{
    auto r = load_recording("/nonexistent/recording.csv");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code(), ENOENT);
}

TEST(Recording, LoadsTheRealRecordings)
{
    auto xsens = load_recording(ACCELD_TEST_DATA_DIR "/xsens_acc.mat");
    ASSERT_TRUE(xsens.ok()) << xsens.error().message();
    EXPECT_EQ(xsens->size(), 51175u);
    EXPECT_NEAR(xsens->t.front(), 0.02984, 1e-12);
    EXPECT_EQ(xsens->h.front(), Eigen::Vector3d(33108, 33329, 36429));
    auto ck = load_recording(ACCELD_TEST_DATA_DIR "/acc_log.csv");
    ASSERT_TRUE(ck.ok()) << ck.error().message();
    EXPECT_EQ(ck->size(), 16000u);
    EXPECT_FALSE(ck->has_time());
}

// A file is read in pieces: lines that straddle a piece's end, a line longer than a piece, CRLF, a missing
// final newline and comments read exactly as the same text parsed whole, and an error far into the file
// names its line.
TEST(Recording, AFileReadInPiecesIsTheTextParsedWhole)
{
    char tmpl[] = "/tmp/acceld-recording-test-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const std::string path = std::string(tmpl) + "/pieces.csv";
    std::string text = "t,x,y,z\r\n# " + std::string(200000, 'c') + "\r\n";
    std::mt19937_64 rng(5);
    std::uniform_int_distribution<int> count(-2000, 2000), pad(0, 40);
    for (int i = 0; i < 20000; ++i)
        text += std::to_string(i) + ".5," + std::string(static_cast<size_t>(pad(rng)), ' ')
            + std::to_string(count(rng)) + "," + std::to_string(count(rng)) + ".25,"
            + std::to_string(count(rng)) + (i % 7 ? "\r\n" : "\n");
    text += "20000,1,2,3"; // no final newline
    auto write = [&](const std::string& content) {
        std::FILE* f = std::fopen(path.c_str(), "wb");
        ASSERT_NE(f, nullptr);
        ASSERT_EQ(std::fwrite(content.data(), 1, content.size(), f), content.size());
        std::fclose(f);
    };
    write(text);
    auto loaded = load_recording(path);
    auto whole = parse_recording(text, path);
    ASSERT_TRUE(loaded.ok()) << loaded.error().message();
    ASSERT_TRUE(whole.ok()) << whole.error().message();
    ASSERT_EQ(loaded->size(), 20001u);
    EXPECT_EQ(loaded->h, whole->h);
    EXPECT_EQ(loaded->t, whole->t);
    EXPECT_EQ(loaded->h.back(), Eigen::Vector3d(1, 2, 3));

    text.insert(text.rfind("20000,"), "17,1,x,3\n");
    write(text);
    auto bad = load_recording(path);
    ::unlink(path.c_str());
    ::rmdir(tmpl);
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message().find(":20003:"), std::string::npos) << bad.error().message();
}

TEST(Recording, UnitsNamesRoundTrip)
{
    for (Units u : { Units::kCounts, Units::kG, Units::kMetresPerS2 })
        EXPECT_EQ(parse_units(units_name(u)), u);
    EXPECT_EQ(parse_units("LSB"), Units::kCounts);
    EXPECT_EQ(parse_units("furlongs"), Units::kUnknown);
}

// Numbers in the common decimal forms are read on a fast path: each must be the double from_chars gives,
// bit for bit, whatever its form (fixed, exponent, integers, signs, many digits, tiny and huge), in blank-
// and comma-separated files alike.
TEST(Recording, EveryDecimalFormReadsAsFromCharsDoes)
{
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::uniform_int_distribution<int> decade(-30, 30), pick(0, 6);
    std::vector<std::string> tokens;
    for (int i = 0; i < 30000; ++i) {
        const double v = unit(rng) * std::pow(10.0, decade(rng));
        char buf[64];
        switch (pick(rng)) {
        case 0:
            std::snprintf(buf, sizeof buf, "%.7e", v);
            break;
        case 1:
            std::snprintf(buf, sizeof buf, "%.17g", v);
            break;
        case 2:
            std::snprintf(buf, sizeof buf, "%.6f", v);
            break;
        case 3:
            std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v * 1e6) % 100000);
            break;
        case 4:
            std::snprintf(buf, sizeof buf, "%.3E", v);
            break;
        case 5:
            std::snprintf(buf, sizeof buf, "%.25f", v);
            break;
        default:
            std::snprintf(buf, sizeof buf, "%.19g", v);
            break;
        }
        tokens.emplace_back(buf);
    }
    tokens.insert(tokens.end(),
        { "0", "-0", "0.0", "-0.000", "9007199254740993", "9007199254740992.0", "1e22", "1e23", "4.9e-324",
            "1.7976931348623157e308", "+12.5", "123456789012345678901" });
    for (const char delimiter : { ' ', ',' }) {
        std::string text = "t,x,y,z\n";
        if (delimiter == ' ')
            text.clear();
        for (size_t i = 0; i + 2 < tokens.size(); i += 3)
            text += std::to_string(i) + delimiter + tokens[i] + delimiter + tokens[i + 1] + delimiter
                + tokens[i + 2] + "\n";
        auto r = parse_recording(text, "numbers");
        ASSERT_TRUE(r.ok()) << r.error().message();
        ASSERT_EQ(r->size(), tokens.size() / 3);
        for (size_t i = 0; i + 2 < tokens.size(); i += 3) {
            for (int k = 0; k < 3; ++k) {
                std::string_view f = tokens[i + static_cast<size_t>(k)];
                if (f.front() == '+')
                    f.remove_prefix(1);
                double expected = 0;
                std::from_chars(f.data(), f.data() + f.size(), expected);
                EXPECT_EQ(std::bit_cast<uint64_t>(r->h[i / 3](k)), std::bit_cast<uint64_t>(expected))
                    << tokens[i + static_cast<size_t>(k)];
            }
        }
    }
}

} // namespace
} // namespace acceld::calib
