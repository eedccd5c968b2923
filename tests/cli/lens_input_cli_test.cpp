// Lens input at the command line (issues 25 and 27): what the readers warn about reaches
// the user, a lens that would be refused on write is refused or repaired on load, and a
// file past the surface limit is refused at once, exit 2.
#include "cli/cli_support.h"

using namespace lr_cli_test;

namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class CliLensInput : public Cli {};

TEST_F(CliLensInput, UnknownZemaxSurfaceKeywordIsAWarningAndTheGlassIsRead) {
  std::string text = read_file(m_dir / "lenses" / "zemax" / "lens1.zmx");
  text.insert(text.find("  GLAS N-SK16"), "  ZZZZ 0\n");
  write_file(m_dir / "unknown.zmx", text);
  const RunResult r = run("lens info unknown.zmx --json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "warning: unknown.zmx:24:3: SURF 1: unknown keyword 'ZZZZ' ignored")) << r.err;
  EXPECT_TRUE(contains(r.out, "1.6207")) << "N-SK16 behind SURF 1, not air";
}

TEST_F(CliLensInput, Latin1CommentConvertsToUtf8Json) {
  write_file(m_dir / "latin1.dat", "# caf\xE9\n0 2 0 10\n50 5 1.5 20\n-50 0 1 20\n");
  const RunResult r = run("lens convert latin1.dat -o latin1.json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(read_file(m_dir / "latin1.json"), " caf\xC3\xA9")) << "U+00E9 as UTF-8";
}

TEST_F(CliLensInput, TenThousandSurfacesAreRefusedAtOnce) {
  std::string table = "0 1 0 10\n";
  for (int i = 1; i < 10000; ++i) table += i % 2 ? "1e6 1 1.5 10\n" : "1e6 1 1 10\n";
  write_file(m_dir / "long.dat", table);
  const RunResult r = run("lens info long.dat", "timeout 60");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "long.dat:201:1: more than 200 surfaces")) << r.err;
}

}  // namespace
