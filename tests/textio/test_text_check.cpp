// The bounded text reader over a buffer (textio/text_check.hpp): the size cap, NUL bytes and overlong
// lines named with their 1-based line, the line count and the line a whole-file error names.
#include <string>
#include "textio/text_check.hpp"
#include "CppUTest/TestHarness.h"

TEST_GROUP(TextCheck) {
    textio::TextError err;
    bool check(const std::string& t, std::size_t max_size = 1000, std::size_t max_line = 10) {
        err = textio::TextError();
        return textio::checkText(t.data(), t.size(), max_size, max_line, err);
    }
};

TEST(TextCheck, AcceptsTextWithinTheLimits) {
    CHECK(check(""));
    CHECK(check("0123456789\n0123456789"));  // exactly max_line, the last line without '\n'
    CHECK(check("a\r\n\n\tb\n"));
}

TEST(TextCheck, NamesTheLineOfANulByteOrAnOverlongLine) {
    CHECK_FALSE(check(std::string("ab\ncd\nx\0y\n", 10)));
    LONGS_EQUAL(3, err.line);
    STRCMP_EQUAL("NUL byte at column 2", err.reason);
    CHECK_FALSE(check("short\n01234567890\nnext\n"));
    LONGS_EQUAL(2, err.line);
    STRCMP_EQUAL("line of 11 bytes is longer than 10", err.reason);
    CHECK_FALSE(check("a\nb\n01234567890"));  // the last line, without '\n'
    LONGS_EQUAL(3, err.line);
}

TEST(TextCheck, SizeCapBeforeAnythingElse) {
    CHECK_FALSE(check(std::string(20, '\0'), 19));
    LONGS_EQUAL(1, err.line);
    STRCMP_EQUAL("file of 20 bytes is over the 19-byte limit", err.reason);
}

TEST(TextCheck, LinesAreCountedAsTheCursorCountsThem) {
    const std::string t = "one\n\nthree\nfour";
    textio::LineCursor cur(t.data(), t.size());
    const char* l = nullptr;
    std::size_t n = 0;
    int lines = 0;
    std::string last;
    while (cur.next(l, n)) { ++lines; last.assign(l, n); LONGS_EQUAL(lines, cur.line()); }
    LONGS_EQUAL(4, lines);
    STRCMP_EQUAL("four", last.c_str());
    LONGS_EQUAL(4, textio::lineCount(t.data(), t.size()));
    LONGS_EQUAL(3, textio::lineCount("a\nb\nc\n", 6));
    LONGS_EQUAL(1, textio::wholeFileLine("", 0));  // an empty file: line 1, never 0
    LONGS_EQUAL(2, textio::wholeFileLine("x\n# y\n", 6));
}
