#include "app/slurm_script.h"

#include <cctype>
#include <filesystem>

#include "core/error.h"

namespace lr {
namespace fs = std::filesystem;

namespace {

bool is_control(unsigned char c) { return c < 0x20 || c == 0x7f; }

// --partition, --time, --mem: Slurm's own names, times and sizes never need more.
void check_sbatch_word(const std::string& option, const std::string& value) {
  for (const char c : value)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || std::string(":-_.,+").find(c) != std::string::npos))
      throw InputError::for_option(option, "unexpected character " + quote_input(std::string(1, c)) + " in " +
                                               quote_input(value));
}

// A log path for an #SBATCH line (see the header): the user's `base` with `%` doubled, then
// Slurm's file name `pattern` (%A, %a, %j), quoted when it holds more than a plain path's
// characters.
std::string sbatch_log_path(const std::string& option, const std::string& base, const std::string& pattern) {
  for (const char c : base)
    if (is_control(static_cast<unsigned char>(c)))
      throw InputError::for_option(option, quote_input(base, 200) +
                                               " holds a control character, which a Slurm job script's #SBATCH line "
                                               "cannot hold; choose another path");
  if (base.find('\\') != std::string::npos ||
      (base.find('"') != std::string::npos && base.find('\'') != std::string::npos))
    throw InputError::for_option(option, quote_input(base, 200) +
                                             " holds a backslash, or both kinds of quote, which a Slurm job script's "
                                             "#SBATCH line cannot hold; choose another path");
  std::string escaped;
  bool plain = true;
  for (const char c : base) {
    escaped += c == '%' ? std::string("%%") : std::string(1, c);
    plain = plain && (std::isalnum(static_cast<unsigned char>(c)) || std::string("/%._-+:,=@").find(c) != std::string::npos);
  }
  if (plain) return escaped + pattern;
  const char quote = base.find('"') == std::string::npos ? '"' : '\'';
  return quote + escaped + pattern + quote;
}

std::string job_name(const SlurmJob& job, const std::string& suffix) {
  std::string name = "lensrender-" + fs::path(job.output).filename().string() + suffix;
  for (char& c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) c = '_';
  return name;
}

std::string sbatch_header(const SlurmJob& job, const std::string& name, const std::string& log_pattern) {
  check_sbatch_word("--partition", job.partition);
  check_sbatch_word("--time", job.time);
  check_sbatch_word("--mem", job.mem);
  std::string h = "#!/bin/bash\n# Written by lensrender slurm (docs/distributed.md).\n";
  h += "#SBATCH --job-name=" + name + "\n#SBATCH --output=" + sbatch_log_path("--output", job.output, log_pattern) + "\n";
  if (!job.partition.empty()) h += "#SBATCH --partition=" + job.partition + "\n";
  if (!job.time.empty()) h += "#SBATCH --time=" + job.time + "\n";
  if (!job.mem.empty()) h += "#SBATCH --mem=" + job.mem + "\n";
  // The merge decodes the shards in parallel row bands: as many cores as a render task.
  if (job.threads > 0) h += "#SBATCH --cpus-per-task=" + std::to_string(job.threads) + "\n";
  return h;
}

}  // namespace

std::string shell_quoted(std::string_view value, const std::string& option) {
  std::string out = "'";
  for (const char c : value) {
    if (c == '\0') throw InputError::for_option(option, "a NUL byte cannot be passed to a command in a job script");
    out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  }
  return out + "'";
}

std::string make_render_script(const SlurmJob& job) {
  LR_CHECK(!job.tasks.empty());
  std::string script = sbatch_header(job, job_name(job, ""), ".slurm-%A_%a.log");
  script += "#SBATCH --array=0-" + std::to_string(job.tasks.size() - 1) + "\nset -euo pipefail\n";
  script += "# One task per missing shard: image shard\ntasks=(";
  for (const SlurmScriptTask& t : job.tasks) script += " \"" + std::to_string(t.image) + " " + std::to_string(t.shard) + "\"";
  script += " )\nset -- ${tasks[$SLURM_ARRAY_TASK_ID]}\n";
  script += "exec " + shell_quoted(job.executable, "lensrender") + " render";
  // An error names the value's option (the argument before it); the last one is the scene.
  std::string previous;
  for (const std::string& arg : job.render_arguments) {
    script += " " + shell_quoted(arg, previous.starts_with("--") ? previous : "scene");
    previous = arg;
  }
  if (job.threads > 0) script += " --threads " + std::to_string(job.threads);
  if (job.checkpoint_s > 0) script += " --checkpoint " + std::to_string(job.checkpoint_s);
  script += " --image \"$1\" --shard \"$2/" + std::to_string(job.shards) + "\" --resume -q -o " +
            shell_quoted(job.output, "--output") + "\n";
  return script;
}

std::string make_merge_script(const SlurmJob& job) {
  std::string script = sbatch_header(job, job_name(job, "-merge"), ".slurm-merge-%j.log");
  script += "set -euo pipefail\nexec " + shell_quoted(job.executable, "lensrender") + " merge";
  for (const std::string& f : job.shard_files) script += " " + shell_quoted(f, "--output");
  if (!job.contact_sheet) script += " --no-contact-sheet";
  return script + " -q -o " + shell_quoted(job.output, "--output") + "\n";
}

}  // namespace lr
