// SPDX-License-Identifier: MIT
// The library's line reader (libacceld/line_parser.c) on the daemon's own lines, checked against
// nlohmann::json, and on hostile ones: every malformed line is refused, none is overrun.
#include <cerrno>
#include <clocale>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <locale.h>
#include <nlohmann/json.hpp>

#include "libacceld/line_parser.h"

namespace {

using json = nlohmann::json;

struct LocaleFree {
    void operator()(locale_t l) const { freelocale(l); }
};

locale_t c_locale()
{
    static std::unique_ptr<std::remove_pointer_t<locale_t>, LocaleFree> loc(
        newlocale(LC_NUMERIC_MASK, "C", static_cast<locale_t>(nullptr)));
    return loc.get();
}

// The line copied into a buffer of exactly its size, so that a read past the end is AddressSanitizer's
// to see. The line's spans point into it: it is kept until the next call.
int parse(const std::string& text, acceld_line& line)
{
    static std::unique_ptr<char[]> exact;
    exact.reset(new char[text.size() ? text.size() : 1]);
    std::memcpy(exact.get(), text.data(), text.size());
    return acceld_line_parse(&line, exact.get(), text.size(), c_locale());
}

int parse_sample(const std::string& text, acceld_sample& s)
{
    acceld_line line {};
    const int r = parse(text, line);
    return r != 0 ? r : acceld_line_sample(&line, &s);
}

std::string decoded(const acceld_span& span, size_t cap = 256)
{
    std::vector<char> buf(cap);
    acceld_line_string(span, buf.data(), buf.size());
    return buf.data();
}

const char* kSample = R"({"class":"SAMPLE","seq":1234,"time":1797215143.810303,"mono":2955.925672,)"
                      R"("raw":[21.40,-34.60,260.60],"g":[0.00121,-0.00214,1.00002],)"
                      R"("ms2":[0.0119,-0.0210,9.8067],"pitch":-0.069,"roll":-0.123,"inclination":0.141,)"
                      R"("calibrated":true,)"
                      R"("health":"ok","averaged":5})";

TEST(LineParser, ReadsTheProtocolsSample)
{
    acceld_sample s {};
    ASSERT_EQ(parse_sample(kSample, s), 0);
    EXPECT_EQ(s.seq, 1234u);
    EXPECT_DOUBLE_EQ(s.time, 1797215143.810303);
    EXPECT_DOUBLE_EQ(s.mono, 2955.925672);
    EXPECT_DOUBLE_EQ(s.raw[2], 260.60);
    EXPECT_DOUBLE_EQ(s.g[1], -0.00214);
    EXPECT_DOUBLE_EQ(s.ms2[2], 9.8067);
    EXPECT_DOUBLE_EQ(s.pitch, -0.069);
    EXPECT_DOUBLE_EQ(s.roll, -0.123);
    EXPECT_DOUBLE_EQ(s.inclination, 0.141);
    EXPECT_TRUE(s.calibrated);
    EXPECT_EQ(s.health, ACCELD_HEALTH_OK);
    EXPECT_EQ(s.averaged, 5u);
    EXPECT_EQ(s.fields,
        ACCELD_FIELD_RAW | ACCELD_FIELD_MS2 | ACCELD_FIELD_AVERAGED | ACCELD_FIELD_HEALTH
            | ACCELD_FIELD_INCLINATION);
    EXPECT_EQ(s.flags, 0u);
    EXPECT_EQ(s.dropped, 0u);
}

// Every SAMPLE of the golden replay (what the daemon writes, byte for byte) reads as nlohmann reads it.
TEST(LineParser, AgreesWithNlohmannOnTheGoldenReplay)
{
    std::ifstream in(std::string(ACCELD_SOURCE_DIR) + "/tests/daemon/data/replay_golden.ndjson");
    ASSERT_TRUE(in);
    size_t n = 0;
    for (std::string text; std::getline(in, text);) {
        const json j = json::parse(text);
        acceld_sample s {};
        // The golden lines leave out the times (they vary from run to run): put them back.
        json full = j;
        full["time"] = 1797215143.25;
        full["mono"] = 12.5 + static_cast<double>(n);
        ASSERT_EQ(parse_sample(full.dump(), s), 0) << text;
        EXPECT_EQ(s.seq, j["seq"].get<uint64_t>());
        for (int i = 0; i < 3; ++i) {
            EXPECT_EQ(s.g[i], j["g"][i].get<double>()) << text;
            EXPECT_EQ(s.raw[i], j["raw"][i].get<double>()) << text;
            EXPECT_EQ(s.ms2[i], j["ms2"][i].get<double>()) << text;
        }
        EXPECT_EQ(s.pitch, j["pitch"].get<double>());
        EXPECT_EQ(s.roll, j["roll"].get<double>());
        ASSERT_TRUE(s.fields & ACCELD_FIELD_INCLINATION) << text;
        EXPECT_EQ(s.inclination, j["inclination"].get<double>());
        EXPECT_EQ(s.calibrated, j["calibrated"].get<bool>());
        EXPECT_EQ((s.flags & ACCELD_SAMPLE_REFERENCE) != 0, j["reference"].get<bool>()) << text;
        EXPECT_EQ(s.mono, 12.5 + static_cast<double>(n));
        ++n;
    }
    EXPECT_GT(n, 300u);
}

// With a zero reference: the flag, and the device frame's angles beside the reference-relative ones.
TEST(LineParser, TheZeroReferenceAndTheFrameAngles)
{
    acceld_sample s {};
    ASSERT_EQ(
        parse_sample(R"({"class":"SAMPLE","seq":7,"time":1,"mono":2,"g":[0,0,1],"pitch":0.01,"roll":-0.02,)"
                     R"("calibrated":true,"reference":true,"frame_pitch":2.8,"frame_roll":-1.2,)"
                     R"("frame_inclination":3.05})",
            s),
        0);
    EXPECT_EQ(s.flags, ACCELD_SAMPLE_REFERENCE);
    EXPECT_EQ(s.fields, ACCELD_FIELD_FRAME_ANGLES);
    EXPECT_EQ(s.frame_pitch, 2.8);
    EXPECT_EQ(s.frame_roll, -1.2);
    EXPECT_EQ(s.frame_inclination, 3.05);
    ASSERT_EQ(parse_sample(R"({"class":"SAMPLE","seq":7,"time":1,"mono":2,"g":[0,0,1],"pitch":0,"roll":0,)"
                           R"("calibrated":true,"reference":false})",
                  s),
        0);
    EXPECT_EQ(s.flags, 0u);
    EXPECT_EQ(s.fields, 0u);
    // A reference that is not true or false, or a frame angle that is not a number, is no sample.
    EXPECT_EQ(parse_sample(R"({"class":"SAMPLE","seq":7,"time":1,"mono":2,"g":[0,0,1],"pitch":0,"roll":0,)"
                           R"("calibrated":true,"reference":1})",
                  s),
        -EPROTO);
    EXPECT_EQ(parse_sample(R"({"class":"SAMPLE","seq":7,"time":1,"mono":2,"g":[0,0,1],"pitch":0,"roll":0,)"
                           R"("calibrated":true,"reference":true,"frame_pitch":"2"})",
                  s),
        -EPROTO);
}

TEST(LineParser, FlagsDroppedAndUnknownMembers)
{
    acceld_sample s {};
    ASSERT_EQ(parse_sample(R"({"class":"SAMPLE","seq":7,"time":1,"mono":2,"g":[0,0,1],"pitch":0,"roll":0,)"
                           R"("calibrated":false,"saturated":true,"gap":true,"dropped":12,)"
                           R"("inclination":0.5,"unknown_member":{"applied":true,"angles":[1,[2]]}})",
                  s),
        0);
    EXPECT_EQ(s.flags, ACCELD_SAMPLE_SATURATED | ACCELD_SAMPLE_GAP);
    EXPECT_EQ(s.dropped, 12u);
    EXPECT_EQ(s.fields, ACCELD_FIELD_INCLINATION) << "raw, ms2, averaged and health were absent";
    EXPECT_EQ(s.inclination, 0.5);
    EXPECT_EQ(s.health, ACCELD_HEALTH_NONE);
    // A verdict the library does not know yet reads as unknown.
    ASSERT_EQ(parse_sample(R"({"class":"SAMPLE","seq":7,"time":1,"mono":2,"g":[0,0,1],"pitch":0,"roll":0,)"
                           R"("calibrated":true,"health":"suspicious"})",
                  s),
        0);
    EXPECT_EQ(s.health, ACCELD_HEALTH_UNKNOWN);
}

TEST(LineParser, ReadsTheOtherClassesMembers)
{
    acceld_line line {};
    ASSERT_EQ(
        parse(R"({"class":"ERROR","code":"busy","message":"calibration \"already\" running\u00e9"})", line),
        0);
    EXPECT_STREQ(line.cls, "ERROR");
    EXPECT_EQ(acceld_line_error_code(line.code), ACCELD_E_BUSY);
    EXPECT_EQ(decoded(line.message), "calibration \"already\" running\xc3\xa9");
    ASSERT_EQ(parse(R"({"class":"ERROR","code":"teapot","message":""})", line), 0);
    EXPECT_EQ(acceld_line_error_code(line.code), ACCELD_E_DAEMON);

    ASSERT_EQ(parse(R"({"class":"VERSION","release":"0.1.0","proto_major":1,"proto_minor":0})", line), 0);
    EXPECT_EQ(line.proto_major, 1);
    EXPECT_TRUE(line.ok & ACCELD_KEY_PROTO_MINOR);
    EXPECT_EQ(decoded(line.release), "0.1.0");

    ASSERT_EQ(parse(R"({"class":"PROGRESS","state":"capturing","pose":3,"poses":12,"fraction":0.271,)"
                    R"("instruction":"Lay it\non a face","standard_errors":{"b_x":0.06}})",
                  line),
        0);
    EXPECT_EQ(line.pose, 3);
    EXPECT_EQ(line.poses, 12);
    EXPECT_DOUBLE_EQ(line.fraction, 0.271);
    EXPECT_EQ(decoded(line.state), "capturing");
    EXPECT_EQ(decoded(line.instruction), "Lay it\non a face");
    acceld_sample s {};
    EXPECT_EQ(acceld_line_sample(&line, &s), -EPROTO) << "not a SAMPLE";
}

TEST(LineParser, AnEscapedKeyNamesTheMemberItDecodesTo)
{
    acceld_line line {};
    ASSERT_EQ(parse(R"({"cl\u0061ss":"SAMPLE","\u0073eq":5})", line), 0);
    EXPECT_STREQ(line.cls, "SAMPLE");
    EXPECT_EQ(line.seq, 5u);
    ASSERT_EQ(parse(R"({"class\u0000x":"SAMPLE"})", line), 0);
    EXPECT_STREQ(line.cls, "") << "a key with a NUL is another key";
}

TEST(LineParser, ARepeatedMemberCountsAsItsLastValue)
{
    acceld_line line {};
    ASSERT_EQ(parse(R"({"class":"ERROR","class":"SAMPLE","seq":1,"seq":"x"})", line), 0);
    EXPECT_STREQ(line.cls, "SAMPLE");
    EXPECT_TRUE(line.seen & ACCELD_KEY_SEQ);
    EXPECT_FALSE(line.ok & ACCELD_KEY_SEQ);
}

// Lines that are not one JSON object: refused whole.
TEST(LineParser, RefusesWhatIsNotOneJsonObject)
{
    const std::vector<std::string> bad = {
        "",
        " ",
        "[]",
        "\"SAMPLE\"",
        "{",
        "{\"class\"",
        "{\"class\":}",
        "{\"class\":\"SAMPLE\",}",
        "{\"class\":\"SAMPLE\"} x",
        "{\"class\":\"SAMPLE\"}{}",
        "{class:\"SAMPLE\"}",
        "{'class':'SAMPLE'}",
        "{\"a\":01}",
        "{\"a\":1.}",
        "{\"a\":.5}",
        "{\"a\":+1}",
        "{\"a\":1e}",
        "{\"a\":-}",
        "{\"a\":NaN}",
        "{\"a\":Infinity}",
        "{\"a\":0x10}",
        "{\"a\":tru}",
        "{\"a\":nul}",
        "{\"a\":[1,]}",
        "{\"a\":[1 2]}",
        "{\"a\":{\"b\"}}",
        "{\"a\":{\"b\":1,}}",
        "{\"a\":\"tab\there\"}",
        std::string("{\"a\":\"nul\0here\"}", 17),
        "{\"a\":\"\\x41\"}",
        "{\"a\":\"\\u12\"}",
        "{\"a\":\"\\ud800\"}", // a lone high surrogate
        "{\"a\":\"\\udc00\"}", // a lone low one
        "{\"a\":\"\\ud800\\u0041\"}",
        "{\"a\":\"\xff\"}", // not UTF-8
        "{\"a\":\"\xc0\xaf\"}", // an overlong '/'
        "{\"a\":\"\xed\xa0\x80\"}", // a surrogate in UTF-8
        "{\"a\":\"\xf4\x90\x80\x80\"}", // past U+10FFFF
        "{\"a\":\"\xe2\x82\"}", // cut short
        "{\"a\":\"unterminated}",
        std::string("{\"a\":1}\0", 8),
    };
    for (const std::string& text : bad) {
        acceld_line line {};
        EXPECT_EQ(parse(text, line), -EPROTO) << "accepted: " << text;
        // nlohmann agrees that none of them is a JSON object (but for the NUL after one: nlohmann takes
        // a NUL for the end of its input).
        const json j = json::parse(text, nullptr, false);
        if (text.find('\0') == std::string::npos) {
            EXPECT_TRUE(j.is_discarded() || !j.is_object()) << text;
        }
    }
}

TEST(LineParser, NestingIsBoundedWithoutRecursion)
{
    const auto nested = [](int depth) {
        return "{\"a\":" + std::string(static_cast<size_t>(depth), '[')
            + std::string(static_cast<size_t>(depth), ']') + "}";
    };
    acceld_line line {};
    EXPECT_EQ(parse(nested(64), line), 0); // 64 levels inside the line's object
    EXPECT_EQ(parse(nested(65), line), -EPROTO);
    EXPECT_EQ(parse(nested(100000), line), -EPROTO);
    EXPECT_EQ(parse("{\"a\":" + std::string(100000, '['), line), -EPROTO);
}

// Objects that are JSON, but not a SAMPLE a program could trust.
TEST(LineParser, RefusesMalformedSamples)
{
    const std::string head = R"({"class":"SAMPLE","time":1,"mono":2,"pitch":0,"roll":0,"calibrated":true,)";
    const std::vector<std::string> bad = {
        head + R"("g":[0,0,1]})", // no seq
        head + R"("seq":-1,"g":[0,0,1]})",
        head + R"("seq":1.5,"g":[0,0,1]})",
        head + R"("seq":1e3,"g":[0,0,1]})",
        head + R"("seq":18446744073709551616,"g":[0,0,1]})", // 2^64
        head + R"("seq":"1","g":[0,0,1]})",
        head + R"("seq":1,"g":[0,0]})",
        head + R"("seq":1,"g":[0,0,1,0]})",
        head + R"("seq":1,"g":[0,"0",1]})",
        head + R"("seq":1,"g":[0,0,[1]]})",
        head + R"("seq":1,"g":{"x":0}})",
        head + R"("seq":1,"g":[0,0,1e999]})", // not finite
        head + R"("seq":1,"g":[0,0,1],"raw":null})", // present and malformed
        head + R"("seq":1,"g":[0,0,1],"averaged":-5})",
        head + R"("seq":1,"g":[0,0,1],"averaged":4294967296})",
        head + R"("seq":1,"g":[0,0,1],"health":1})",
        head + R"("seq":1,"g":[0,0,1],"gap":"yes"})",
        head + R"("seq":1,"g":[0,0,1],"dropped":-1})",
        head + R"("seq":1,"g":[0,0,1],"pitch":"0"})",
        head + R"("seq":1,"g":[0,0,1],"roll":1)" + std::string(80, '0')
            + "}", // longer than a number the library reads
        R"({"class":"sample","seq":1,"time":1,"mono":2,"g":[0,0,1],"pitch":0,"roll":0,"calibrated":true})",
    };
    for (const std::string& text : bad) {
        acceld_sample s {};
        EXPECT_EQ(parse_sample(text, s), -EPROTO) << "accepted: " << text;
    }
    acceld_sample s {};
    EXPECT_EQ(parse_sample(head + R"("seq":18446744073709551615,"g":[0,0,1]})", s), 0);
    EXPECT_EQ(s.seq, UINT64_MAX);
}

// The "C" locale passed in, not the program's: a German LC_NUMERIC changes nothing.
TEST(LineParser, NumbersDoNotDependOnTheProgramsLocale)
{
    locale_t comma = newlocale(LC_NUMERIC_MASK, "de_DE.UTF-8", static_cast<locale_t>(nullptr));
    if (comma == static_cast<locale_t>(nullptr))
        comma = newlocale(LC_NUMERIC_MASK, "C.UTF-8", static_cast<locale_t>(nullptr));
    ASSERT_NE(comma, static_cast<locale_t>(nullptr));
    const locale_t previous = uselocale(comma);
    acceld_sample s {};
    const int r = parse_sample(kSample, s);
    uselocale(previous);
    freelocale(comma);
    ASSERT_EQ(r, 0);
    EXPECT_DOUBLE_EQ(s.pitch, -0.069);
}

TEST(LineParser, StringsDecodeAndCutOnACharacterBoundary)
{
    acceld_line line {};
    ASSERT_EQ(parse(R"({"message":"a\"b\\c\/d\b\f\n\r\t \u00e9 \ud83d\ude00 \u20ac"})", line), 0);
    EXPECT_EQ(decoded(line.message), "a\"b\\c/d\b\f\n\r\t \xc3\xa9 \xf0\x9f\x98\x80 \xe2\x82\xac");
    ASSERT_EQ(parse("{\"message\":\"\xc3\xa9\xc3\xa9\xc3\xa9\"}", line), 0);
    EXPECT_EQ(decoded(line.message, 4), "\xc3\xa9") << "a cut keeps whole characters";
    EXPECT_EQ(decoded(line.message, 1), "");
    ASSERT_EQ(parse(R"({"message":"before\u0000after"})", line), 0);
    EXPECT_EQ(decoded(line.message), "before");
}

} // namespace

// Members by name, for LEVEL, STEADY and ALARM: nested objects, escaped and repeated keys, and values
// of the wrong type refused by the typed readers.
TEST(LineParser, FindsMembersByNameInLinesAndNestedObjects)
{
    const std::string text = R"({"class":"LEVEL","reference":true,"offset":{"pitch":2.001,"roll":-1.498},)"
                             R"("rotation":[[1,0,0],[0,1,0],[0,0,1]],"m\u0065thod":"reversal","saved":1,)"
                             R"("nested":{"reference":false},"reference":false,"g":[1,2])"
                             "}";
    acceld_line line {};
    ASSERT_EQ(parse(text, line), 0);
    const acceld_span obj = { text.data(), text.size() };
    acceld_span v {};
    int b = -1;
    ASSERT_EQ(acceld_line_find(obj, "reference", &v), 1);
    ASSERT_TRUE(acceld_value_bool(v, &b));
    EXPECT_EQ(b, 0) << "the last of a repeated key, and never a nested object's";
    ASSERT_EQ(acceld_line_find(obj, "method", &v), 1) << "an escaped key names what it decodes to";
    acceld_span s {};
    ASSERT_TRUE(acceld_value_string(v, &s));
    EXPECT_EQ(decoded(s), "reversal");
    EXPECT_EQ(acceld_line_find(obj, "pitch", &v), 0) << "only the object's own members";
    ASSERT_EQ(acceld_line_find(obj, "offset", &v), 1);
    acceld_span inner {};
    ASSERT_EQ(acceld_line_find(v, "roll", &inner), 1);
    double d = 0;
    ASSERT_TRUE(acceld_value_double(inner, c_locale(), &d));
    EXPECT_EQ(d, -1.498);
    ASSERT_EQ(acceld_line_find(obj, "rotation", &v), 1);
    double r[3][3] = {};
    ASSERT_TRUE(acceld_value_matrix3(v, c_locale(), r));
    EXPECT_EQ(r[0][0], 1.0);
    EXPECT_EQ(r[2][2], 1.0);
    EXPECT_EQ(r[1][2], 0.0);
    // The wrong type for what is asked: refused, not coerced.
    ASSERT_EQ(acceld_line_find(obj, "saved", &v), 1);
    EXPECT_FALSE(acceld_value_bool(v, &b));
    uint64_t n = 0;
    EXPECT_TRUE(acceld_value_count(v, &n));
    EXPECT_FALSE(acceld_value_string(v, &s));
    ASSERT_EQ(acceld_line_find(obj, "g", &v), 1);
    double g[3] = {};
    EXPECT_FALSE(acceld_value_vec3(v, c_locale(), g)) << "two numbers are not a vector";
    EXPECT_FALSE(acceld_value_matrix3(v, c_locale(), r));
    ASSERT_EQ(acceld_line_find(obj, "class", &v), 1);
    EXPECT_FALSE(acceld_value_double(v, c_locale(), &d));
    // A \u0000 in a key names nothing the library looks up; an escaped backslash before "u0000" is no NUL.
    const std::string nul = R"({"x\u0000":1,"a\\u0000b":2})";
    ASSERT_EQ(parse(nul, line), 0);
    EXPECT_EQ(acceld_line_find({ nul.data(), nul.size() }, "x", &v), 0);
    ASSERT_EQ(acceld_line_find({ nul.data(), nul.size() }, "a\\u0000b", &v), 1);
    EXPECT_EQ(std::string(v.p, v.n), "2");
    // Not an object.
    const std::string array = "[1,2]";
    EXPECT_EQ(acceld_line_find({ array.data(), array.size() }, "x", &v), -EPROTO);
    const std::string empty = "{}";
    EXPECT_EQ(acceld_line_find({ empty.data(), empty.size() }, "x", &v), 0);
}

TEST(LineParser, AMatrixIsThreeRowsOfThreeFiniteNumbers)
{
    double r[3][3] = {};
    for (const char* bad :
        { "[[1,0,0],[0,1,0]]", "[[1,0,0],[0,1,0],[0,0,1],[0,0,0]]", "[[1,0,0],[0,1,0],[0,0]]",
            "[[1,0,0],[0,1,0],[0,0,\"1\"]]", "[[1,0,0],[0,1,0],[0,0,1e999]]", "[1,2,3]", "{}" }) {
        const std::string text = bad;
        EXPECT_FALSE(acceld_value_matrix3({ text.data(), text.size() }, c_locale(), r)) << bad;
    }
    const std::string good = "[ [1, 2, 3] , [4,5,6],[7,8,9.5] ]";
    ASSERT_TRUE(acceld_value_matrix3({ good.data(), good.size() }, c_locale(), r));
    EXPECT_EQ(r[1][0], 4.0);
    EXPECT_EQ(r[2][2], 9.5);
}
