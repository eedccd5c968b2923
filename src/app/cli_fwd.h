#pragma once
// The CLI11 types that the app's headers name. Debian's CLI11 (2.1) is header-only and
// <CLI/CLI.hpp> costs about 6 s of compile per translation unit, in each of CI's three
// trees; so the headers forward-declare, and only the files that build or run a parser
// include CLI11 itself.
namespace CLI {
class App;
class Validator;
}  // namespace CLI
