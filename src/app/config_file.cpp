#include "app/config_file.h"

#include <sstream>
#include <string_view>

#include "core/error.h"

namespace lr {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// The value of a `key = value` line without a trailing comment: a "quoted string" (kept
// with its quotes), an [array] (from '['), or a bare word.
std::string_view value_without_comment(std::string_view value) {
  if (!value.empty() && (value.front() == '"' || value.front() == '\'')) {
    const size_t close = value.find(value.front(), 1);
    return close == std::string_view::npos ? value : value.substr(0, close + 1);
  }
  return trim(value.substr(0, value.find('#')));
}

const CLI::Option* find_option(const CLI::App& app, const std::string& key) {
  for (const std::string& name : {"--" + key, "-" + key, key})
    if (const CLI::Option* opt = app.get_option_no_throw(name)) return opt;
  return nullptr;
}

std::string config_path(const CLI::App& app) {
  const CLI::Option* config = app.get_config_ptr();
  if (config != nullptr && !config->results().empty()) return config->results().back();
  return "--config";
}

}  // namespace

std::vector<CLI::ConfigItem> StrictTomlConfig::from_config(std::istream& input) const {
  std::ostringstream buffer;
  buffer << input.rdbuf();
  std::string text = buffer.str();
  // Editors on Windows start UTF-8 files with a byte order mark; lens files skip it too.
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  std::istringstream lines(text);
  std::string line_text;
  for (int line = 1; std::getline(lines, line_text); ++line) {
    const std::string_view l = trim(line_text);
    if (l.empty() || l.front() == '#' || l.front() == ';') continue;
    auto fail = [&](const std::string& what) { throw InputError(FileLoc{config_path(m_app), line, 0}, what); };
    if (l.front() == '[') {
      if (l.back() != ']') fail("expected a section name in brackets, found " + quote_input(l));
      const std::string_view section = trim(l.substr(1, l.size() - 2));
      // [render] holds the render options, as the subcommand does (main.cpp); [default] is
      // CLI11's name for the top level.
      if (section != "render" && section != "default") fail("unknown section " + quote_input(l));
      continue;
    }
    const size_t eq = l.find('=');
    if (eq == std::string_view::npos) fail("expected key = value, found " + quote_input(l));
    std::string key(trim(l.substr(0, eq)));
    if (key.size() >= 2 && key.front() == '"' && key.back() == '"') key = key.substr(1, key.size() - 2);
    const std::string_view value = value_without_comment(trim(l.substr(eq + 1)));
    // Options of the `render` subcommand are the top-level ones (main.cpp).
    const std::string bare_key = key.starts_with("render.") ? key.substr(7) : key;
    const CLI::Option* opt = find_option(m_app, bare_key);
    // CLI11 would report it as "INI was not able to parse KEY", without the line.
    if (opt == nullptr) fail("unknown key " + quote_input(key));
    if (!value.empty() && value.front() == '[')
      fail(key + ": expected one value, found an array " + quote_input(value) +
           " (a series is written as a string: film = \"36,36.5\")");
    if (opt->get_expected_max() == 0 && value != "true" && value != "false")
      fail(key + ": expected true or false, found " + quote_input(value));
  }
  std::istringstream again(text);
  return CLI::ConfigTOML::from_config(again);
}

}  // namespace lr
