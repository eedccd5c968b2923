// Fuzz target: the Slurm job scripts (app/slurm_script.h) with any bytes in every path and
// sbatch option (issue 25: a newline in -o ran as a command on the compute node). The input
// is split at NUL-free separators into the fields of a SlurmJob; each script is either refused
// with an InputError or has the structure a shell and sbatch read as intended:
//  - the #SBATCH lines come first, one per option, and hold no control character;
//  - every command line splits (POSIX quoting: '...', "...", backslash) into words with no
//    quote left open and no control character outside quotes, and the exec line's words
//    are exactly the executable, the arguments and the paths given, in order;
// which is what `bash -n` and a shell's word splitting would check, without a shell.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "app/slurm_script.h"
#include "core/error.h"

namespace {

using lr::SlurmJob;

// One line's words after POSIX quote removal ('...', "...", a backslash outside quotes);
// false when a quote stays open or a control byte stands outside quotes. `$...` stays as
// written (the script's own "$1").
bool split_words(std::string_view line, std::vector<std::string>& words) {
  words.clear();
  std::string word;
  bool in_word = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == ' ') {
      if (in_word) words.push_back(word);
      word.clear();
      in_word = false;
    } else if (c == '\\') {
      if (i + 1 >= line.size()) return false;
      word += line[++i];
      in_word = true;
    } else if (c == '\'') {
      const size_t end = line.find('\'', i + 1);
      if (end == std::string_view::npos) return false;
      word.append(line.substr(i + 1, end - i - 1));
      i = end;
      in_word = true;
    } else if (c == '"') {
      size_t j = i + 1;
      for (; j < line.size() && line[j] != '"'; ++j) {
        if (line[j] == '\\' && j + 1 < line.size()) ++j;
        word += line[j];
      }
      if (j >= line.size()) return false;
      i = j;
      in_word = true;
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      return false;
    } else {
      word += c;
      in_word = true;
    }
  }
  if (in_word) words.push_back(word);
  return true;
}

// Lines of a script at its unquoted newlines (a newline inside '...' belongs to its word).
std::vector<std::string> script_lines(const std::string& script) {
  std::vector<std::string> lines;
  std::string line;
  char quote = 0;
  bool escaped = false;
  for (const char c : script) {
    if (c == '\n' && quote == 0 && !escaped) {
      lines.push_back(line);
      line.clear();
      continue;
    }
    if (escaped) {
      escaped = false;
    } else if (line.rfind("#", 0) != 0 || quote != 0) {  // quotes in comments do not count
      if (quote == 0 && c == '\\') escaped = true;
      else if (quote == 0 && (c == '\'' || c == '"')) quote = c;
      else if (quote == c) quote = 0;
    }
    line += c;
  }
  if (!line.empty() || quote != 0) lines.push_back(line);
  return lines;
}

// A finding: what is wrong and the script, then abort (libFuzzer keeps the input).
[[noreturn]] void fail(const char* what, const std::string& script) {
  std::fprintf(stderr, "fuzz_slurm_script: %s in:\n%s\n", what, script.c_str());
  std::abort();
}

void check_script(const std::string& script, const std::vector<std::string>& expected_exec_prefix,
                  const std::vector<std::string>& expected_exec_suffix) {
  const std::vector<std::string> lines = script_lines(script);
  if (lines.size() < 3 || lines[0] != "#!/bin/bash") fail("no #!/bin/bash line", script);
  bool header = true;
  bool exec_seen = false;
  std::vector<std::string> words;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (line.rfind("#SBATCH ", 0) == 0) {
      if (!header) fail("an #SBATCH line after a command", script);  // sbatch would not read it
      for (const char c : line)
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) fail("a control character in an #SBATCH line", script);
      continue;
    }
    if (line.rfind("#", 0) == 0) continue;
    header = false;
    if (!split_words(line, words)) fail("an open quote or an unquoted control character", script);
    if (words.empty() || words[0] != "exec") continue;
    if (exec_seen) fail("a second exec line", script);
    exec_seen = true;
    // exec, then the expected words at the start and at the end; anything else (fixed
    // options) in between.
    if (words.size() < 1 + expected_exec_prefix.size() + expected_exec_suffix.size()) fail("too few exec words", script);
    for (size_t k = 0; k < expected_exec_prefix.size(); ++k)
      if (words[1 + k] != expected_exec_prefix[k]) fail("an exec word that is not the value given", script);
    for (size_t k = 0; k < expected_exec_suffix.size(); ++k)
      if (words[words.size() - expected_exec_suffix.size() + k] != expected_exec_suffix[k])
        fail("an exec word that is not the value given", script);
  }
  if (!exec_seen) fail("no exec line", script);
}

// The next field of the input: up to the next 0xff byte.
std::string next_field(std::string_view& rest) {
  const size_t end = rest.find('\xff');
  std::string field(rest.substr(0, end));
  rest = end == std::string_view::npos ? std::string_view() : rest.substr(end + 1);
  return field;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  SlurmJob job;
  job.executable = next_field(rest);
  job.output = next_field(rest);
  job.partition = next_field(rest);
  job.time = next_field(rest);
  job.mem = next_field(rest);
  const std::string scene = next_field(rest);
  job.render_arguments = {"--lens", next_field(rest), "--env", next_field(rest), scene};
  job.shard_files = {next_field(rest), next_field(rest)};
  job.tasks = {{1, 1}, {1, 2}};
  job.shards = 2;
  job.threads = size % 3;
  job.checkpoint_s = double(size % 2) * 30;
  job.contact_sheet = size % 5 != 0;
  try {
    check_script(lr::make_render_script(job), {job.executable, "render", "--lens", job.render_arguments[1], "--env",
                                               job.render_arguments[3], scene},
                 {"-o", job.output});
  } catch (const lr::InputError&) {
  }
  try {
    check_script(lr::make_merge_script(job), {job.executable, "merge", job.shard_files[0], job.shard_files[1]},
                 {"-o", job.output});
  } catch (const lr::InputError&) {
  }
  return 0;
}
