// User input echoed in messages (issue 14): cut, and escaped so that binary bytes and
// terminal escape sequences never reach the terminal, while UTF-8 text stays readable.
#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

namespace lr {
namespace {

TEST(ErrorMessages, QuotedInputIsCutWithItsLength) {
  const std::string line(1 << 20, 'x');
  const std::string q = quote_input(line);
  EXPECT_LT(q.size(), 100u);
  EXPECT_EQ(q, "'" + std::string(60, 'x') + "...' (1048576 bytes)");
  EXPECT_EQ(quote_input("36.5"), "'36.5'");
  EXPECT_EQ(quote_input(""), "''");
}

TEST(ErrorMessages, ControlAndInvalidBytesAreEscaped) {
  // ESC [ 2 J clears a terminal; 0x9b is CSI as a C1 control; 0xff is never UTF-8.
  EXPECT_EQ(quote_input("a\x1b[2Jb"), "'a\\x1b[2Jb'");
  EXPECT_EQ(quote_input(std::string("\0\xff\n", 3)), "'\\x00\\xff\\x0a'");
  EXPECT_EQ(quote_input("\xc2\x9b"), "'\\xc2\\x9b'");
  EXPECT_EQ(quote_input("\xEF\xBB\xBF" "50"), "'\\xef\\xbb\\xbf50'");
  // A truncated sequence and an overlong form are not UTF-8.
  EXPECT_EQ(quote_input("\xe2\x82"), "'\\xe2\\x82'");
  EXPECT_EQ(quote_input("\xc0\xaf"), "'\\xc0\\xaf'");
}

TEST(ErrorMessages, ValidUtf8StaysReadable) {
  EXPECT_EQ(quote_input("Objektiv 50\xc2\xb0 \xe2\x82\xac"), "'Objektiv 50\xc2\xb0 \xe2\x82\xac'");
  // Cut by characters, never inside one.
  const std::string euros = [] {
    std::string s;
    for (int i = 0; i < 100; ++i) s += "\xe2\x82\xac";
    return s;
  }();
  const std::string q = quote_input(euros, 10);
  EXPECT_EQ(q.substr(0, 31), "'" + euros.substr(0, 30));
  EXPECT_NE(q.find("...' (300 bytes)"), std::string::npos) << q;
}

TEST(ErrorMessages, PrintableMessageIsOneLineAndCut) {
  // A newline inside (a file name's, a glTF node name's) would start a line the input wrote
  // (issue 25): \x0a. Tabs stay; trailing newlines (a library's message) go.
  EXPECT_EQ(printable_message("a: b\n\tc\x07"), "a: b\\x0a\tc\\x07");
  EXPECT_EQ(printable_message("cannot read image: bad\n\n"), "cannot read image: bad");
  EXPECT_EQ(printable_message("x.gltf: node 'n\nlensrender: fake'"), "x.gltf: node 'n\\x0alensrender: fake'");
  const std::string cut = printable_message(std::string(5000, 'y'), 100);
  EXPECT_EQ(cut, std::string(100, 'y') + "... (message cut at 100 characters)");
}

TEST(ErrorMessages, PrintableTextKeepsLinesAndInlineDoesNot) {
  // A whole output (lens info) keeps its layout; a piece of input inside a line does not.
  EXPECT_EQ(printable_text("a\n\tb\x1b]0;t\x07\n"), "a\n\tb\\x1b]0;t\\x07\n");
  EXPECT_EQ(printable_inline("a\nb\tc\x1b[2J\r"), "a\\x0ab\tc\\x1b[2J\\x0d");
  EXPECT_EQ(printable_inline(std::string("nul\0byte", 8)), "nul\\x00byte");
  EXPECT_EQ(printable_inline("caf\xc3\xa9 \xe9"), "caf\xc3\xa9 \\xe9") << "UTF-8 stays, Latin-1 does not";
  EXPECT_EQ(printable_inline(std::string(5000, 'z')).size(), 5000u) << "nothing cut";
}

}  // namespace
}  // namespace lr
