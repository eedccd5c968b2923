// `--config FILE`: the TOML subset CLI11 reads (key = value lines, [render] sections), made
// strict where CLI11 is lenient: a flag takes only true or false (CLI11 also takes "yes",
// "on", 1 and quoted strings), and no option takes an array (CLI11 would keep the last
// element of `spp = [1, 2]`). Mistakes are InputErrors naming the file and line.
#pragma once
#include <istream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace lr {

class StrictTomlConfig : public CLI::ConfigTOML {
 public:
  // `app` decides which keys are flags; it must outlive this formatter.
  explicit StrictTomlConfig(const CLI::App& app) : m_app(app) {}
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;

 private:
  const CLI::App& m_app;
};

}  // namespace lr
