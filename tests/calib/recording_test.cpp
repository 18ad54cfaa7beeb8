// SPDX-License-Identifier: MIT
// Recording loader: layouts, header names, units hints and the errors for bad input.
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

TEST(Recording, UnitsNamesRoundTrip)
{
    for (Units u : { Units::kCounts, Units::kG, Units::kMetresPerS2 })
        EXPECT_EQ(parse_units(units_name(u)), u);
    EXPECT_EQ(parse_units("LSB"), Units::kCounts);
    EXPECT_EQ(parse_units("furlongs"), Units::kUnknown);
}

} // namespace
} // namespace acceld::calib
